//! Lyapunov equations for the stability certificate (Theorem 2): the
//! continuous `Aᵀ P + P A = −Q` ([`lyap`]) and the discrete
//! `Aᵀ P A − P = −Q` ([`dlyap`]), plus the spectral quantities the
//! certificate reports (eigenvalues, spectral abscissa/radius, 2-norm).
//!
//! Sizes are design-time small (n ≤ [`MAX_DIM`]), so the equations are solved
//! as one vectorized (Kronecker) linear system with LU, refined once, and the
//! residual is always recomputed and returned: a certificate must carry the
//! evidence that its `P` solves the equation, not just the claim.

use nalgebra::{Complex, DMatrix};

/// Largest matrix the vectorized solver accepts (the linear system is n² × n²).
pub const MAX_DIM: usize = 16;

/// Relative residual above which a solution is rejected rather than returned.
pub const MAX_RELATIVE_RESIDUAL: f64 = 1e-8;

/// Why a Lyapunov equation (or a stability check) could not be answered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LyapError {
    /// `A` (or `Q`) is not square.
    #[error("matrix is {rows}×{cols}, expected square")]
    NotSquare {
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// `A` and `Q` have different sizes.
    #[error("A is {a}×{a} but Q is {q}×{q}")]
    DimensionMismatch {
        /// Size of `A`.
        a: usize,
        /// Size of `Q`.
        q: usize,
    },
    /// The system would be larger than the vectorized solver is meant for.
    #[error("dimension {n} exceeds the supported maximum {max}")]
    TooLarge {
        /// Size of `A`.
        n: usize,
        /// [`MAX_DIM`].
        max: usize,
    },
    /// The empty matrix has no Lyapunov function worth certifying.
    #[error("empty matrix")]
    Empty,
    /// An entry is NaN or infinite.
    #[error("matrix has a non-finite entry")]
    NonFinite,
    /// No unique solution: two eigenvalues sum to ~0 (continuous) or
    /// multiply to ~1 (discrete). `closest` is the smallest |λᵢ+λⱼ| or |λᵢλⱼ−1|.
    #[error("equation is singular: eigenvalue condition violated (closest {closest:e})")]
    Singular {
        /// How close the eigenvalue condition came to failing.
        closest: f64,
    },
    /// `A` is not Hurwitz (needed for `P ≻ 0` in continuous time).
    #[error("matrix is not Hurwitz: spectral abscissa {abscissa}")]
    NotHurwitz {
        /// Largest real part of an eigenvalue (≥ 0 here).
        abscissa: f64,
    },
    /// `A` is not Schur stable (needed for `P ≻ 0` in discrete time).
    #[error("matrix is not Schur stable: spectral radius {radius}")]
    NotSchurStable {
        /// Largest |eigenvalue| (≥ 1 here).
        radius: f64,
    },
    /// An eigenvalue or singular-value iteration did not converge.
    #[error("{what} did not converge")]
    NoConvergence {
        /// Which iteration.
        what: &'static str,
    },
    /// The computed `P` does not satisfy the equation to working accuracy.
    #[error("relative residual {residual:e} exceeds {max:e}")]
    ResidualTooLarge {
        /// The backward error reached.
        residual: f64,
        /// [`MAX_RELATIVE_RESIDUAL`].
        max: f64,
    },
}

/// A solved Lyapunov equation with its verification.
#[derive(Debug, Clone)]
pub struct LyapSolution {
    /// The solution; symmetric (exactly) whenever `Q` is symmetric.
    pub p: DMatrix<f64>,
    /// `‖R‖_F / (‖Q‖_F + c‖P‖_F)` for the residual `R` of the equation, with
    /// `c = 2‖A‖_F` (continuous) or `‖A‖_F² + 1` (discrete): a backward
    /// error, comparable to machine epsilon for a well-solved equation.
    pub relative_residual: f64,
    /// `‖R‖_F / ‖Q‖_F`, the residual relative to the right-hand side.
    pub residual_over_q: f64,
}

#[derive(Clone, Copy)]
enum Kind {
    Continuous,
    Discrete,
}

/// Solves `Aᵀ P + P A = −Q` (python-control's `lyap` with this sign
/// convention). Unique solution iff no two eigenvalues of `A` sum to zero;
/// `P ≻ 0` for `Q ≻ 0` iff `A` is Hurwitz (check with [`require_hurwitz`]).
pub fn lyap(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<LyapSolution, LyapError> {
    solve(a, q, Kind::Continuous)
}

/// Solves `Aᵀ P A − P = −Q` (python-control's `dlyap`). Unique solution iff
/// no two eigenvalues of `A` multiply to one; `P ≻ 0` for `Q ≻ 0` iff `A` is
/// Schur stable (check with [`require_schur`]).
pub fn dlyap(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<LyapSolution, LyapError> {
    solve(a, q, Kind::Discrete)
}

fn solve(a: &DMatrix<f64>, q: &DMatrix<f64>, kind: Kind) -> Result<LyapSolution, LyapError> {
    let n = check_square(a)?;
    let nq = check_square(q)?;
    if n != nq {
        return Err(LyapError::DimensionMismatch { a: n, q: nq });
    }
    if n > MAX_DIM {
        return Err(LyapError::TooLarge { n, max: MAX_DIM });
    }
    if !q.iter().all(|x| x.is_finite()) {
        return Err(LyapError::NonFinite);
    }
    let scale = a.norm().max(1.0);
    let eig = eigenvalues(a)?;
    let closest = closest_degeneracy(&eig, kind);
    let tol = 1e-10
        * match kind {
            Kind::Continuous => scale,
            Kind::Discrete => scale * scale,
        };
    if closest <= tol {
        return Err(LyapError::Singular { closest });
    }
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    // Column-major vec: vec(XPY) = (Yᵀ ⊗ X) vec(P).
    let m = match kind {
        Kind::Continuous => eye.kronecker(&at) + at.kronecker(&eye),
        Kind::Discrete => at.kronecker(&at) - DMatrix::<f64>::identity(n * n, n * n),
    };
    let lu = m.clone().lu();
    let rhs = -vec_of(q);
    let mut x = lu.solve(&rhs).ok_or(LyapError::Singular { closest })?;
    // One step of iterative refinement: cheap, and halves the digits lost.
    let r = &rhs - &m * &x;
    if let Some(dx) = lu.solve(&r) {
        x += dx;
    }
    let mut p = DMatrix::from_column_slice(n, n, x.as_slice());
    if is_symmetric(q) {
        p = (&p + p.transpose()) * 0.5;
    }
    if !p.iter().all(|v| v.is_finite()) {
        return Err(LyapError::Singular { closest });
    }
    let residual = match kind {
        Kind::Continuous => &at * &p + &p * a + q,
        Kind::Discrete => &at * &p * a - &p + q,
    };
    let an = a.norm();
    let operator = match kind {
        Kind::Continuous => 2.0 * an,
        Kind::Discrete => an * an + 1.0,
    };
    let rn = residual.norm();
    let relative_residual = rn / (q.norm() + operator * p.norm()).max(f64::MIN_POSITIVE);
    let residual_over_q = rn / q.norm().max(f64::MIN_POSITIVE);
    if relative_residual.is_nan() || relative_residual > MAX_RELATIVE_RESIDUAL {
        return Err(LyapError::ResidualTooLarge {
            residual: relative_residual,
            max: MAX_RELATIVE_RESIDUAL,
        });
    }
    Ok(LyapSolution {
        p,
        relative_residual,
        residual_over_q,
    })
}

fn check_square(a: &DMatrix<f64>) -> Result<usize, LyapError> {
    let (rows, cols) = a.shape();
    if rows != cols {
        return Err(LyapError::NotSquare { rows, cols });
    }
    if rows == 0 {
        return Err(LyapError::Empty);
    }
    Ok(rows)
}

fn vec_of(q: &DMatrix<f64>) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_column_slice(q.as_slice())
}

fn is_symmetric(q: &DMatrix<f64>) -> bool {
    (q - q.transpose()).norm() <= 1e-14 * q.norm()
}

fn closest_degeneracy(eig: &[Complex<f64>], kind: Kind) -> f64 {
    let mut closest = f64::INFINITY;
    for (i, li) in eig.iter().enumerate() {
        for lj in &eig[i..] {
            let d = match kind {
                Kind::Continuous => (li + lj).norm(),
                Kind::Discrete => (li * lj - 1.0).norm(),
            };
            closest = closest.min(d);
        }
    }
    closest
}

/// Eigenvalues of a real square matrix (complex pairs included), from a
/// real Schur decomposition. Errors instead of looping on NaN input.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, LyapError> {
    check_square(a)?;
    if !a.iter().all(|x| x.is_finite()) {
        return Err(LyapError::NonFinite);
    }
    let schur = a
        .clone()
        .try_schur(f64::EPSILON, 10_000)
        .ok_or(LyapError::NoConvergence { what: "Schur" })?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Largest real part of the eigenvalues: negative iff `A` is Hurwitz.
pub fn spectral_abscissa(a: &DMatrix<f64>) -> Result<f64, LyapError> {
    Ok(eigenvalues(a)?
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max))
}

/// Largest eigenvalue modulus: below one iff `A` is Schur stable.
pub fn spectral_radius(a: &DMatrix<f64>) -> Result<f64, LyapError> {
    Ok(eigenvalues(a)?.iter().map(|l| l.norm()).fold(0.0, f64::max))
}

/// The spectral abscissa, or [`LyapError::NotHurwitz`] if it is not negative.
pub fn require_hurwitz(a: &DMatrix<f64>) -> Result<f64, LyapError> {
    let abscissa = spectral_abscissa(a)?;
    if abscissa < 0.0 {
        Ok(abscissa)
    } else {
        Err(LyapError::NotHurwitz { abscissa })
    }
}

/// The spectral radius, or [`LyapError::NotSchurStable`] if it is not below one.
pub fn require_schur(a: &DMatrix<f64>) -> Result<f64, LyapError> {
    let radius = spectral_radius(a)?;
    if radius < 1.0 {
        Ok(radius)
    } else {
        Err(LyapError::NotSchurStable { radius })
    }
}

/// The induced 2-norm (largest singular value); the bounds are stated in it.
pub fn spectral_norm(a: &DMatrix<f64>) -> Result<f64, LyapError> {
    if !a.iter().all(|x| x.is_finite()) {
        return Err(LyapError::NonFinite);
    }
    if a.is_empty() {
        return Ok(0.0);
    }
    let svd = a
        .clone()
        .try_svd(false, false, f64::EPSILON, 10_000)
        .ok_or(LyapError::NoConvergence { what: "SVD" })?;
    Ok(svd.singular_values.iter().copied().fold(0.0, f64::max))
}

/// Extreme eigenvalues `(λ_min, λ_max)` of a symmetric matrix (λ_P⁻, λ_P⁺).
pub fn symmetric_extremes(p: &DMatrix<f64>) -> Result<(f64, f64), LyapError> {
    check_square(p)?;
    if !p.iter().all(|x| x.is_finite()) {
        return Err(LyapError::NonFinite);
    }
    let eig =
        p.clone()
            .try_symmetric_eigen(f64::EPSILON, 10_000)
            .ok_or(LyapError::NoConvergence {
                what: "symmetric eigen",
            })?;
    let lo = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    Ok((lo, hi))
}
