//! General design-time tools under python-control's names: `eig`, `acker`,
//! `place` (single input) and `lqr` (continuous time). Used to cross-check the
//! chain formulas and for systems that are not in Brunovsky form.

use super::ControlError;
use super::poles::{Pole, characteristic_polynomial, validate_poles};
use nalgebra::{DMatrix, SVD};

fn check_square(what: &'static str, m: &DMatrix<f64>) -> Result<usize, ControlError> {
    if m.nrows() != m.ncols() {
        return Err(ControlError::Dimension {
            what,
            expected: m.nrows(),
            got: m.ncols(),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite { what });
    }
    Ok(m.nrows())
}

fn check_rows(what: &'static str, m: &DMatrix<f64>, rows: usize) -> Result<(), ControlError> {
    if m.nrows() != rows {
        return Err(ControlError::Dimension {
            what,
            expected: rows,
            got: m.nrows(),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite { what });
    }
    Ok(())
}

/// Eigenvalues of a square matrix, sorted by real then imaginary part.
pub fn eig(a: &DMatrix<f64>) -> Result<Vec<Pole>, ControlError> {
    check_square("eig: matrix", a)?;
    let mut ev: Vec<Pole> = a.clone().complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok(ev)
}

/// Ackermann's formula: the row K with eig(A − BK) = `poles`, for a single
/// input B (n×1). Refuses uncontrollable pairs.
pub fn acker(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[Pole],
) -> Result<DMatrix<f64>, ControlError> {
    let n = check_square("acker: A", a)?;
    check_rows("acker: B", b, n)?;
    if b.ncols() != 1 {
        return Err(ControlError::MultiInput { columns: b.ncols() });
    }
    validate_poles(poles, n)?;
    let coeffs = characteristic_polynomial(poles)?;
    // Controllability matrix [b, Ab, …, Aⁿ⁻¹b].
    let mut ctrb = DMatrix::zeros(n, n);
    let mut col = b.clone();
    for j in 0..n {
        ctrb.set_column(j, &col.column(0));
        col = a * col;
    }
    let sv = ctrb.clone().svd(false, false).singular_values;
    let (max, min) = (sv.max(), sv.min());
    if min.is_nan() || min <= 1e-12 * max {
        return Err(ControlError::Uncontrollable);
    }
    let inv = ctrb.try_inverse().ok_or(ControlError::Uncontrollable)?;
    // φ(A) = Aⁿ + c₁Aⁿ⁻¹ + … + cₙI by Horner.
    let mut phi = DMatrix::identity(n, n);
    for c in &coeffs {
        phi = a * phi + DMatrix::identity(n, n) * *c;
    }
    Ok(DMatrix::from_rows(&[inv.row(n - 1).clone_owned()]) * phi)
}

/// python-control's `place`; here single-input only, computed by [`acker`].
pub fn place(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[Pole],
) -> Result<DMatrix<f64>, ControlError> {
    acker(a, b, poles)
}

/// Result of [`lqr`].
#[derive(Debug, Clone, PartialEq)]
pub struct Lqr {
    /// Optimal gain K = R⁻¹ Bᵀ S (u = −Kx).
    pub k: DMatrix<f64>,
    /// Stabilizing solution S of the Riccati equation.
    pub s: DMatrix<f64>,
    /// Closed-loop eigenvalues eig(A − BK).
    pub poles: Vec<Pole>,
}

/// Continuous-time LQR: minimizes ∫ xᵀQx + uᵀRu. Solves the algebraic
/// Riccati equation AᵀS + SA − SBR⁻¹BᵀS + Q = 0 from the stable invariant
/// subspace of the Hamiltonian, found with the matrix sign function
/// (scaled Newton iteration), then checks the residual and that A − BK is Hurwitz.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, ControlError> {
    let n = check_square("lqr: A", a)?;
    check_rows("lqr: B", b, n)?;
    if check_square("lqr: Q", q)? != n {
        return Err(ControlError::Dimension {
            what: "lqr: Q",
            expected: n,
            got: q.nrows(),
        });
    }
    let m = b.ncols();
    if check_square("lqr: R", r)? != m {
        return Err(ControlError::Dimension {
            what: "lqr: R",
            expected: m,
            got: r.nrows(),
        });
    }
    if (q - q.transpose()).amax() > 1e-12 * (1.0 + q.amax()) {
        return Err(ControlError::NotPositiveDefinite {
            what: "lqr: Q (not symmetric)",
        });
    }
    let r_inv = r
        .clone()
        .cholesky()
        .ok_or(ControlError::NotPositiveDefinite { what: "lqr: R" })?
        .inverse();
    let g = b * &r_inv * b.transpose();
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let w = matrix_sign(h)?;
    // (W + I) annihilates the stable subspace span[I; S]:
    // [W12; W22 + I] S = −[W11 + I; W21].
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let s = SVD::new(lhs, true, true)
        .solve(&rhs, 1e-14)
        .map_err(|e| ControlError::Riccati {
            reason: e.to_string(),
        })?;
    let s = (&s + s.transpose()) * 0.5;
    let residual = a.transpose() * &s + &s * a - &s * &g * &s + q;
    let scale = 1.0 + q.norm() + (a.transpose() * &s).norm() + (&s * &g * &s).norm();
    let small = residual.norm() <= 1e-9 * scale;
    if !small {
        return Err(ControlError::Riccati {
            reason: format!(
                "residual {:.3e} too large (no stabilizing solution?)",
                residual.norm()
            ),
        });
    }
    let k = &r_inv * b.transpose() * &s;
    let poles = eig(&(a - b * &k))?;
    if poles.iter().any(|p| p.re.is_nan() || p.re >= 0.0) {
        return Err(ControlError::Riccati {
            reason: "closed loop A − BK is not Hurwitz".into(),
        });
    }
    Ok(Lqr { k, s, poles })
}

/// sign(H) by the determinant-scaled Newton iteration Z ← (cZ + (cZ)⁻¹)/2.
fn matrix_sign(mut z: DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    let dim = z.nrows() as f64;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
        let inv = lu.try_inverse().ok_or_else(|| ControlError::Riccati {
            reason:
                "Hamiltonian has eigenvalues on the imaginary axis (not stabilizable/detectable?)"
                    .into(),
        })?;
        let c = (-log_det / dim).exp();
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm();
        z = next;
        if !change.is_finite() {
            break;
        }
        if change <= 1e-13 * z.norm() {
            return Ok(z);
        }
    }
    Err(ControlError::Riccati {
        reason: "matrix sign iteration did not converge".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::super::poles::real_poles;
    use super::*;

    #[test]
    fn acker_on_a_double_integrator_matches_the_chain_formula() {
        let a = DMatrix::from_row_slice(2, 2, &[0., 1., 0., 0.]);
        let b = DMatrix::from_row_slice(2, 1, &[0., 1.]);
        let k = place(&a, &b, &real_poles(&[-1.0, -3.0])).unwrap();
        assert!((k[(0, 0)] - 3.0).abs() < 1e-12 && (k[(0, 1)] - 4.0).abs() < 1e-12);
    }

    #[test]
    fn uncontrollable_and_multi_input_are_refused() {
        let a = DMatrix::from_row_slice(2, 2, &[-1., 0., 0., -2.]);
        let b = DMatrix::from_row_slice(2, 1, &[1., 0.]);
        assert_eq!(
            acker(&a, &b, &real_poles(&[-1.0, -3.0])),
            Err(ControlError::Uncontrollable)
        );
        let b2 = DMatrix::identity(2, 2);
        assert!(matches!(
            place(&a, &b2, &real_poles(&[-1.0, -3.0])),
            Err(ControlError::MultiInput { .. })
        ));
    }

    #[test]
    fn lqr_of_the_double_integrator_has_the_known_solution() {
        // Q = I, R = 1: K = (1, √3).
        let a = DMatrix::from_row_slice(2, 2, &[0., 1., 0., 0.]);
        let b = DMatrix::from_row_slice(2, 1, &[0., 1.]);
        let lqr = lqr(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap();
        assert!((lqr.k[(0, 0)] - 1.0).abs() < 1e-10, "{}", lqr.k);
        assert!((lqr.k[(0, 1)] - 3f64.sqrt()).abs() < 1e-10, "{}", lqr.k);
    }

    #[test]
    fn lqr_refuses_a_bad_weight() {
        let a = DMatrix::from_row_slice(1, 1, &[1.0]);
        let b = DMatrix::from_row_slice(1, 1, &[1.0]);
        let r = DMatrix::from_row_slice(1, 1, &[-1.0]);
        assert!(matches!(
            lqr(&a, &b, &DMatrix::identity(1, 1), &r),
            Err(ControlError::NotPositiveDefinite { .. })
        ));
    }
}
