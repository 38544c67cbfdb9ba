//! lyap / dlyap: residuals, symmetry, definiteness, closed forms, errors.

use flatcrypt::control::lyapunov::{
    LyapError, dlyap, lyap, require_hurwitz, require_schur, spectral_radius, symmetric_extremes,
};
use nalgebra::DMatrix;
use proptest::prelude::*;

fn eye(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

fn continuous_residual(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    (a.transpose() * p + p * a + q).norm() / q.norm()
}

fn discrete_residual(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> f64 {
    (a.transpose() * p * a - p + q).norm() / q.norm()
}

#[test]
fn scalar_closed_forms() {
    // −2aP = −q → P = q/(2a); a²P − P = −q → P = q/(1 − a²).
    let a = DMatrix::from_element(1, 1, -3.0);
    let q = DMatrix::from_element(1, 1, 2.0);
    let p = lyap(&a, &q).unwrap().p[(0, 0)];
    assert!((p - 1.0 / 3.0).abs() < 1e-15);
    let ad = DMatrix::from_element(1, 1, 0.5);
    let pd = dlyap(&ad, &q).unwrap().p[(0, 0)];
    assert!((pd - 2.0 / 0.75).abs() < 1e-14);
}

#[test]
fn two_by_two_closed_form() {
    // A = [[0,1],[−k1,−k2]], Q = I: P = [[(k1²+k1+k2²)/(2k1k2), 1/(2k1)], [1/(2k1), (k1+1)/(2k1k2)]].
    let (k1, k2) = (3.0, 4.0);
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k1, -k2]);
    let sol = lyap(&a, &eye(2)).unwrap();
    let expected = DMatrix::from_row_slice(
        2,
        2,
        &[
            (k1 * k1 + k1 + k2 * k2) / (2.0 * k1 * k2),
            1.0 / (2.0 * k1),
            1.0 / (2.0 * k1),
            (k1 + 1.0) / (2.0 * k1 * k2),
        ],
    );
    assert!((&sol.p - &expected).norm() < 1e-14, "{}", sol.p);
    assert!(sol.relative_residual < 1e-15);
}

#[test]
fn discrete_rotation_contraction() {
    // A = ρ·rotation: AᵀA = ρ²I, so P = I/(1 − ρ²).
    let (rho, th) = (0.9_f64, 0.7_f64);
    let a = DMatrix::from_row_slice(2, 2, &[th.cos(), -th.sin(), th.sin(), th.cos()]) * rho;
    let sol = dlyap(&a, &eye(2)).unwrap();
    assert!((&sol.p - eye(2) / (1.0 - rho * rho)).norm() < 1e-12);
}

#[test]
fn general_nonsymmetric_q() {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 0.0, -2.0, 1.0, 0.5, 0.0, -3.0]);
    let q = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, -1.0, 0.5, 0.0, 4.0, 1.0, 2.0]);
    let sol = lyap(&a, &q).unwrap();
    assert!(continuous_residual(&a, &sol.p, &q) < 1e-12);
    let ad = &a * 0.2;
    let sol = dlyap(&ad, &q).unwrap();
    assert!(discrete_residual(&ad, &sol.p, &q) < 1e-12);
}

#[test]
fn structured_errors() {
    // Eigenvalues ±1 sum to zero: no unique continuous solution.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    assert!(matches!(lyap(&a, &eye(2)), Err(LyapError::Singular { .. })));
    // Eigenvalues 2 and 1/2 multiply to one: no unique discrete solution.
    let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
    assert!(matches!(
        dlyap(&a, &eye(2)),
        Err(LyapError::Singular { .. })
    ));
    // A rotation has |λ| = 1.
    let r = DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]);
    assert!(matches!(
        dlyap(&r, &eye(2)),
        Err(LyapError::Singular { .. })
    ));
    assert!(matches!(
        require_schur(&r),
        Err(LyapError::NotSchurStable { .. })
    ));
    // A pure integrator is not Hurwitz, and λ = 0 + 0 is singular.
    let z = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -1.0]);
    assert!(matches!(
        require_hurwitz(&z),
        Err(LyapError::NotHurwitz { .. })
    ));
    assert!(matches!(lyap(&z, &eye(2)), Err(LyapError::Singular { .. })));
    let nan = DMatrix::from_element(2, 2, f64::NAN);
    assert!(matches!(lyap(&nan, &eye(2)), Err(LyapError::NonFinite)));
    assert!(matches!(
        lyap(&DMatrix::zeros(2, 3), &eye(2)),
        Err(LyapError::NotSquare { rows: 2, cols: 3 })
    ));
    assert!(matches!(
        lyap(&-eye(2), &eye(3)),
        Err(LyapError::DimensionMismatch { a: 2, q: 3 })
    ));
    assert!(matches!(
        lyap(&-eye(17), &eye(17)),
        Err(LyapError::TooLarge { .. })
    ));
}

/// A random matrix shifted so that its spectral abscissa is `-margin`.
fn hurwitz(n: usize, entries: &[f64], margin: f64) -> DMatrix<f64> {
    let m = DMatrix::from_fn(n, n, |i, j| entries[i * n + j]);
    let abscissa = m
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    m - DMatrix::identity(n, n) * (abscissa + margin)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_hurwitz_gives_spd_solution(
        n in 1usize..=8,
        entries in prop::collection::vec(-3.0f64..3.0, 64),
        margin in 0.1f64..2.0,
    ) {
        let a = hurwitz(n, &entries, margin);
        let sol = lyap(&a, &eye(n)).unwrap();
        prop_assert!(sol.relative_residual <= 1e-10, "residual {}", sol.relative_residual);
        prop_assert_eq!(&sol.p, &sol.p.transpose());
        let (lo, _) = symmetric_extremes(&sol.p).unwrap();
        prop_assert!(lo > 0.0);
    }

    #[test]
    fn random_schur_gives_spd_solution(
        n in 1usize..=8,
        entries in prop::collection::vec(-3.0f64..3.0, 64),
        target in 0.05f64..0.95,
    ) {
        let m = DMatrix::from_fn(n, n, |i, j| entries[i * n + j]);
        let rho = spectral_radius(&m).unwrap();
        prop_assume!(rho > 1e-3);
        let a = m * (target / rho);
        let sol = dlyap(&a, &eye(n)).unwrap();
        prop_assert!(sol.relative_residual <= 1e-10, "residual {}", sol.relative_residual);
        prop_assert_eq!(&sol.p, &sol.p.transpose());
        // P = Σ (Aᵀ)^k A^k ⪰ I.
        let (lo, _) = symmetric_extremes(&sol.p).unwrap();
        prop_assert!(lo >= 1.0 - 1e-9);
    }
}
