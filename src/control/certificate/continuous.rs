//! The continuous-time ultimate bound of Theorem 2, eq. (28), and a tighter
//! convolution bound `δ ∫₀^∞ ‖e^{A_e s}‖₂ ds`.
//!
//! With `V = eᵀPe`, `A_eᵀP + PA_e = −I` and `‖g_e‖ ≤ δ`,
//! `V̇ ≤ −‖e‖² + 2λ_P⁺δ‖e‖` (26). Khalil's Lemma 9.2 (c₁ = λ_P⁻, c₂ = λ_P⁺,
//! c₃ = 1, c₄ = 2λ_P⁺, θ = λ) gives, for every λ ∈ (0, 1),
//! `‖e(t)‖ ≤ √(λ_P⁺/λ_P⁻) e^{−(1−λ)t/(2λ_P⁺)} ‖e(0)‖` until it enters the ball
//! of radius `b = 2(λ_P⁺)^{3/2} δ / (λ √λ_P⁻)`. The paper's (28) prints
//! `b` without the factor 2; that is not a valid bound for λ > 1/2 (the
//! scalar `ẋ = −x + δ` reaches δ, above the printed radius), so the
//! certificate uses Khalil's constant and reports the literal one beside it.

use nalgebra::DMatrix;
use serde::Serialize;

use super::CertError;
use super::series::{Channel, series_radius};
use crate::control::lyapunov::spectral_norm;

/// Eq. (28) evaluated for one λ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContinuousBound {
    /// The λ ∈ (0,1) trading radius against convergence rate.
    pub lambda: f64,
    /// Ultimate radius `2(λ_P⁺)^{3/2}δ/(λ√λ_P⁻)` (Khalil, Lemma 9.2).
    pub radius: f64,
    /// The paper's (28) as printed, `(λ_P⁺)^{3/2}δ/(λ√λ_P⁻)`: for comparison only.
    pub radius_paper_literal: f64,
    /// `inf_λ radius = 2(λ_P⁺)^{3/2}δ/√λ_P⁻` (λ → 1, where the rate vanishes).
    pub radius_infimum: f64,
    /// Exponential rate `(1−λ)/(2λ_P⁺)` of the transient envelope.
    pub rate: f64,
    /// Transient gain `√(λ_P⁺/λ_P⁻)`.
    pub overshoot: f64,
    /// Time after which `‖e(t)‖ ≤ radius`, from the given ‖e(0)‖ (0 if already inside).
    pub time_to_enter: f64,
}

/// Evaluates (28) (with Khalil's constant) for `λ_P⁻ = lambda_min`, `λ_P⁺ = lambda_max`.
pub fn lyapunov_bound(
    lambda_min: f64,
    lambda_max: f64,
    delta: f64,
    lambda: f64,
    e0: f64,
) -> Result<ContinuousBound, CertError> {
    if !(lambda > 0.0 && lambda < 1.0) {
        return Err(CertError::InvalidParameter {
            what: "lambda",
            value: lambda,
        });
    }
    if !(lambda_min > 0.0 && lambda_max >= lambda_min && lambda_max.is_finite()) {
        return Err(CertError::NotPositiveDefinite { lambda_min });
    }
    let literal = lambda_max.powf(1.5) * delta / (lambda * lambda_min.sqrt());
    let radius = 2.0 * literal;
    let overshoot = (lambda_max / lambda_min).sqrt();
    let rate = (1.0 - lambda) / (2.0 * lambda_max);
    let start = overshoot * e0;
    let time_to_enter = if start <= radius {
        0.0
    } else {
        (start / radius).ln() / rate
    };
    Ok(ContinuousBound {
        lambda,
        radius,
        radius_paper_literal: literal,
        radius_infimum: radius * lambda,
        rate,
        overshoot,
        time_to_enter,
    })
}

/// Rigorous upper bound on `δ ∫₀^∞ ‖e^{A s}‖₂ ds`, the sharpest ultimate
/// radius for `ė = Ae + g`, `‖g‖ ≤ δ`. Computed as
/// `δ h e^{‖A‖h} Σ_k ‖e^{Akh}‖` with `h = 0.005/‖A‖` (≤ 0.5 % + quadrature slack).
pub fn convolution_radius(a: &DMatrix<f64>, delta: f64) -> Result<f64, CertError> {
    let norm = spectral_norm(a)?;
    if norm == 0.0 {
        return Err(CertError::SlowDecay { terms: 0 });
    }
    let h = 0.005 / norm;
    let step = (a * h).exp();
    let n = a.nrows();
    let series = series_radius(
        &step,
        &[Channel {
            gain: DMatrix::identity(n, n),
            bound: 1.0,
        }],
    )?;
    Ok(delta * h * (norm * h).exp() * series.radius)
}
