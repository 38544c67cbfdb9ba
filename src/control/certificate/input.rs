//! The plain-data inputs of [`super::certify`], deserializable from JSON so
//! `flatcrypt certify` can read them from a file.

use serde::{Deserialize, Serialize};

use super::disturbance::Disturbance;
use super::mismatch::LoopMismatch;
use super::sampled::Integrator;

/// Everything [`super::certify`] needs, as plain data (deserializable from JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CertificateInput {
    /// Chain orders γᵢ.
    pub orders: Vec<usize>,
    /// `K_i` (length γᵢ), `v_i = v_ref,i − K_i(ẑ_i − z_ref,i)`.
    pub feedback_gains: Vec<Vec<f64>>,
    /// `L_i` (length γᵢ).
    pub observer_gains: Vec<Vec<f64>>,
    /// The continuous-time disturbance bound δ.
    pub disturbance: Disturbance,
    /// λ ∈ (0,1) of (27)–(28): larger → smaller radius, slower envelope.
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// ‖e(0)‖₂ in error coordinates, for the entry time.
    pub initial_error: f64,
    /// The sampled loop, if it is to be certified too.
    #[serde(default)]
    pub sampled: Option<SampledInput>,
}

fn default_lambda() -> f64 {
    0.5
}

fn default_margin() -> f64 {
    0.1
}

/// The sampled loop: period, cloud integrator, per-sample disturbances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledInput {
    /// Sampling period T > 0.
    pub period: f64,
    /// The cloud's observer integrator (ignored for `A_d` if `a_d` is given).
    pub integrator: Integrator,
    /// Per-sample disturbance bounds.
    pub noise: SampledNoise,
    /// Bounds on the reference, to include the integrator's model mismatch.
    #[serde(default)]
    pub reference: Option<ReferenceBound>,
    /// The discrete error matrix probed from the real cloud step (row-major 2n×2n).
    #[serde(default)]
    pub a_d: Option<Vec<Vec<f64>>>,
    /// The loop that runs: its linearized departure from the model (the
    /// input map applied with estimated states), per sample of the horizon.
    #[serde(default)]
    pub mismatch: Option<LoopMismatch>,
    /// Free-response allowance: entry time is for `‖e_k‖ ≤ (1+margin)·radius`.
    #[serde(default = "default_margin")]
    pub margin: f64,
}

/// Per-sample disturbance of the sampled error recursion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SampledNoise {
    /// ℓ2 bounds on the errors of v (applied and used by the observer), of
    /// the stored observer state ẑ⁺, and of the measurement y.
    Channels {
        /// Bound on the error of v, per sample.
        v: f64,
        /// Bound on the error of the stored ẑ⁺, per sample.
        z: f64,
        /// Bound on the error of y, per sample.
        y: f64,
    },
    /// `w = G ω`, `‖ω‖₂ ≤ delta`, G given row-major (default: identity).
    Direct {
        /// Bound on ‖ω‖₂ per sample.
        delta: f64,
        /// G (2n × k), how ω enters the error state.
        #[serde(default)]
        gain: Option<Vec<Vec<f64>>>,
    },
}

/// Sup-over-time ℓ2 bounds of the reference, for its per-sample terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReferenceBound {
    /// sup ‖z_ref(t)‖₂.
    pub z_ref: f64,
    /// sup ‖v_ref(t)‖₂.
    pub v_ref: f64,
    /// sup ‖v̇_ref(t)‖₂ (v_ref is held over a sample by the cloud).
    pub v_ref_rate: f64,
}
