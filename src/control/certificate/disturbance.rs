//! The disturbance bound δ of Theorem 2: either given directly, or from the
//! paper's constants (22)–(25), `δᵢ = αᵢ|ε_n + ε_q| + βᵢ ε_CKKS`, combined as
//! `δ = √(δ₁² + δ₂²)` (the 2-norm of the stacked disturbance `(g₁, g₂)`).

use serde::{Deserialize, Serialize};

use super::CertError;
use super::brunovsky::ChainSystem;

/// Inputs to the paper's constants (22)–(25). Optional fields default to the
/// values implied by the chain system (max |gain entry|, n = Σγᵢ, m = p = #chains).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperConstants {
    /// |ε_n + ε_q|: encryption noise plus quantization error per scalar.
    pub eps_nq: f64,
    /// ε_CKKS: the error of one encrypted product (Lemma 1).
    pub eps_ckks: f64,
    /// Bound ‖ẑ̃‖_∞ on the estimated tracking error entering the products.
    pub zhat_inf: f64,
    /// ‖K‖_max; default: largest |entry| of K.
    #[serde(default)]
    pub k_max: Option<f64>,
    /// ‖L‖_max; default: largest |entry| of L.
    #[serde(default)]
    pub l_max: Option<f64>,
    /// State dimension n in (22)–(25); default Σγᵢ.
    #[serde(default)]
    pub n: Option<usize>,
    /// Input dimension m; default the number of chains.
    #[serde(default)]
    pub m: Option<usize>,
    /// Output dimension p; default the number of chains.
    #[serde(default)]
    pub p: Option<usize>,
}

/// How the continuous-time disturbance bound δ is specified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Disturbance {
    /// δ itself: a bound on ‖g_e(t)‖₂ in the error coordinates.
    Direct {
        /// The bound, ≥ 0.
        delta: f64,
    },
    /// δ from the paper's constants (22)–(25).
    Paper(PaperConstants),
}

/// Every intermediate of (22)–(25), so a reader can check the arithmetic.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeltaBreakdown {
    /// Brunovsky dimension Σγᵢ.
    pub n: usize,
    /// Number of inputs in (22).
    pub m: usize,
    /// Number of outputs in (24).
    pub p: usize,
    /// ‖K‖_max used.
    pub k_max: f64,
    /// ‖L‖_max used.
    pub l_max: f64,
    /// (22): weight of the quantization and noise errors in the feedback.
    pub alpha1: f64,
    /// (23): weight of the CKKS error in the feedback.
    pub beta1: f64,
    /// (24): α₁ plus the observer's share.
    pub alpha2: f64,
    /// (25): β₁ plus the observer's share.
    pub beta2: f64,
    /// α₁|ε_n + ε_q| + β₁ε_CKKS.
    pub delta1: f64,
    /// α₂|ε_n + ε_q| + β₂ε_CKKS.
    pub delta2: f64,
    /// √(δ₁² + δ₂²).
    pub delta: f64,
}

/// Evaluates (22)–(25) literally and combines δ₁, δ₂.
pub fn paper_delta(c: &PaperConstants, sys: &ChainSystem) -> Result<DeltaBreakdown, CertError> {
    for (what, v) in [
        ("eps_nq", c.eps_nq),
        ("eps_ckks", c.eps_ckks),
        ("zhat_inf", c.zhat_inf),
    ] {
        nonneg(what, v)?;
    }
    let k_max = match c.k_max {
        Some(v) => nonneg("k_max", v)?,
        None => sys.k.amax(),
    };
    let l_max = match c.l_max {
        Some(v) => nonneg("l_max", v)?,
        None => sys.l.amax(),
    };
    let n = c.n.unwrap_or(sys.state_dim());
    let m = c.m.unwrap_or(sys.chains());
    let p = c.p.unwrap_or(sys.chains());
    let (nf, mf, pf) = (n as f64, m as f64, p as f64);
    let s2 = std::f64::consts::SQRT_2;
    let alpha1 = nf * mf.sqrt() * (k_max * s2 + mf.sqrt() * c.zhat_inf) + mf.sqrt(); // (22)
    let beta1 = (nf * mf).sqrt(); // (23)
    let alpha2 = alpha1 + pf * nf.sqrt() * (l_max * s2 + nf.sqrt() * c.zhat_inf) + nf.sqrt(); // (24)
    let beta2 = beta1 + (nf * pf).sqrt(); // (25)
    let delta1 = alpha1 * c.eps_nq + beta1 * c.eps_ckks;
    let delta2 = alpha2 * c.eps_nq + beta2 * c.eps_ckks;
    Ok(DeltaBreakdown {
        n,
        m,
        p,
        k_max,
        l_max,
        alpha1,
        beta1,
        alpha2,
        beta2,
        delta1,
        delta2,
        delta: delta1.hypot(delta2),
    })
}

/// `v` if it is finite and ≥ 0, else a structured error naming it.
pub(super) fn nonneg(what: &'static str, v: f64) -> Result<f64, CertError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(CertError::InvalidParameter { what, value: v })
    }
}
