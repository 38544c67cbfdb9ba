//! The loop that runs, not only the flat-input model: the plant applies the
//! input map Ψ with the *estimated* state, so its step departs from the
//! model's `z⁺ = Φz + Γv` by a term that grows with the estimation error.
//! Linearized along the reference, that departure is `D_k e_k + d_k η_v`
//! (n-vector, per sample k), and it enters both halves of `e = (x, ε)`
//! through `E_m = [I; I]` (the observer does not see it). Folded into the
//! disturbance the certificate already handles, a small-gain argument keeps
//! the bound rigorous for the linearized loop:
//!
//! Factor `D_k = U_k S_k V_kᵀ` (SVD), `F_k = E_m U_k S_k^{1/2}`,
//! `H_k = S_k^{1/2} V_kᵀ`, so `w̃_k = H_k e_k` is what feeds back. From
//! `e_0 = 0`, with `i = k − 1 − j`,
//!
//! ```text
//! γ = max_k Σ_{j<k} ‖H_k A_d^j F_i‖              (loop gain of w̃)
//! β = max_k Σ_{j<k} Σ_c ‖H_k A_d^j E_c‖ b_c      (noise into w̃)
//! φ = max_k Σ_{j<k} ‖A_d^j F_i‖                   (w̃ into e)
//! ```
//!
//! where the channels c are the model's noise channels plus the input-noise
//! mismatch `E_m d_k η_v` (bound `ζ = max_k ‖d_k‖ b_v`). If γ < 1,
//! `‖w̃‖_∞ ≤ β/(1 − γ)` and
//!
//! ```text
//! ‖e_k‖ ≤ R_noise + R_ζ + φ β/(1 − γ)      for every k of the horizon,
//! ```
//!
//! `R_noise` the model's series radius and `R_ζ = ζ Σ_j ‖A_d^j E_m‖`. The
//! balanced factorization keeps the structure of `D_k` (its range is the
//! plant's input direction, its kernel the tracking error), which a bound
//! through `max_k ‖D_k‖` alone would lose. Norms inside the sums are
//! Frobenius norms (upper bounds of the spectral norm, cheap for the
//! N²/2 products of a long horizon).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::CertError;
use super::series::Channel;
use crate::control::lyapunov::spectral_norm;

/// The linearized departure of the loop that runs from the model, one
/// entry per sample of the horizon (from the closed loop's probe of
/// the real plant step, or given in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopMismatch {
    /// `D_k` (n × 2n, row-major): ∂(z⁺_real − Φz − Γv)/∂e at sample k.
    pub state: Vec<Vec<Vec<f64>>>,
    /// `d_k` (n × p, row-major): ∂(z⁺_real − Φz − Γv)/∂η_v at sample k
    /// (the v error reaches the plant through Ψ, not exactly as Γη_v).
    pub input_noise: Vec<Vec<Vec<f64>>>,
}

/// The radius of the loop that runs (linearized), and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MismatchBound {
    /// Samples of the horizon the bound covers.
    pub samples: usize,
    /// `max_k ‖D_k‖₂`: how strongly the estimation error moves the plant.
    pub mismatch_norm: f64,
    /// γ < 1, the small-gain condition that makes the bound exist.
    pub loop_gain: f64,
    /// β: bound on the fed-back `‖w̃‖` produced by the noise alone.
    pub noise_to_mismatch: f64,
    /// φ: gain from the fed-back `w̃` to `e`.
    pub mismatch_to_error: f64,
    /// ζ = `max_k ‖d_k‖₂ · b_v`, per-sample bound of the input-noise mismatch.
    pub input_noise_bound: f64,
    /// `R_ζ`: its series radius through `E_m`.
    pub radius_input_noise: f64,
    /// `φβ/(1−γ)`: what the fed-back mismatch adds.
    pub radius_feedback: f64,
    /// The model's noise radius `R_noise` the terms are added to.
    pub radius_model: f64,
    /// `R_noise + R_ζ + φβ/(1−γ)`: bound on the loop that runs.
    pub radius: f64,
}

/// Bounds the linearized loop `e⁺ = (A_d + E_m D_k) e + Σ_c E_c ω_c +
/// E_m d_k η_v` from `e_0 = 0` over the samples of `mismatch`.
/// `noise` are the model's channels, `v_bound` the bound of η_v (p =
/// `inputs` entries), `radius_model` their series radius.
pub fn mismatch_radius(
    a_d: &DMatrix<f64>,
    mismatch: &LoopMismatch,
    noise: &[Channel],
    (v_bound, inputs): (f64, usize),
    radius_model: f64,
) -> Result<MismatchBound, CertError> {
    let n_e = a_d.nrows();
    let n = n_e / 2;
    let samples = mismatch.state.len();
    if mismatch.input_noise.len() != samples {
        return Err(CertError::Shape {
            what: "mismatch.input_noise (one matrix per sample)",
            rows: mismatch.input_noise.len(),
            cols: 0,
            expected_rows: samples,
            expected_cols: 0,
        });
    }
    let mut e_m = DMatrix::zeros(n_e, n);
    for i in 0..n {
        e_m[(i, i)] = 1.0;
        e_m[(n + i, i)] = 1.0;
    }
    // Balanced factors of every D_k, and the input-noise bound ζ.
    let mut fs = Vec::with_capacity(samples);
    let mut hs = Vec::with_capacity(samples);
    let (mut mismatch_norm, mut zeta) = (0.0f64, 0.0f64);
    for k in 0..samples {
        let d = super::matrix("mismatch.state", &mismatch.state[k], n, n_e)?;
        let dv = super::matrix("mismatch.input_noise", &mismatch.input_noise[k], n, inputs)?;
        zeta = zeta.max(spectral_norm(&dv)? * v_bound);
        let svd = d
            .try_svd(true, true, f64::EPSILON, 10_000)
            .ok_or(CertError::Lyapunov {
                stage: "mismatch SVD",
                source: crate::control::lyapunov::LyapError::NoConvergence { what: "SVD" },
            })?;
        let root = DMatrix::from_diagonal(&svd.singular_values.map(f64::sqrt));
        mismatch_norm = mismatch_norm.max(svd.singular_values.max());
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return Err(CertError::NonFinite {
                what: "mismatch.state",
            });
        };
        fs.push(&e_m * (u * &root));
        hs.push(root * v_t);
    }
    let mut channels: Vec<Channel> = noise.to_vec();
    channels.push(Channel {
        gain: e_m.clone(),
        bound: zeta,
    });
    // Sums over j < k, accumulated per k (power outer, so each A_d^j is
    // formed once).
    let mut gamma = vec![0.0; samples];
    let mut beta = vec![0.0; samples];
    let mut phi = vec![0.0; samples];
    let mut power = DMatrix::<f64>::identity(n_e, n_e);
    // Σ_{j<N} ‖A_d^j E_m‖ for R_ζ (over the horizon: e_0 = 0).
    let mut through_m = 0.0;
    for j in 0..samples.saturating_sub(1) {
        through_m += (&power * &e_m).norm();
        let through: Vec<DMatrix<f64>> = channels.iter().map(|c| &power * &c.gain).collect();
        for (i, f) in fs.iter().enumerate().take(samples - 1 - j) {
            let k = i + 1 + j;
            let pf = &power * f;
            phi[k] += pf.norm();
            gamma[k] += (&hs[k] * pf).norm();
        }
        for k in j + 1..samples {
            beta[k] += through
                .iter()
                .zip(&channels)
                .map(|(g, c)| (&hs[k] * g).norm() * c.bound)
                .sum::<f64>();
        }
        power = a_d * &power;
    }
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let (loop_gain, noise_to_mismatch, mismatch_to_error) = (max(&gamma), max(&beta), max(&phi));
    // NaN fails too.
    if loop_gain.is_nan() || loop_gain >= 1.0 {
        return Err(CertError::LoopGain { gain: loop_gain });
    }
    let radius_input_noise = zeta * through_m;
    let radius_feedback = mismatch_to_error * noise_to_mismatch / (1.0 - loop_gain);
    Ok(MismatchBound {
        samples,
        mismatch_norm,
        loop_gain,
        noise_to_mismatch,
        mismatch_to_error,
        input_noise_bound: zeta,
        radius_input_noise,
        radius_feedback,
        radius_model,
        radius: radius_model + radius_input_noise + radius_feedback,
    })
}
