//! Ultimate bounds of `e⁺ = A e + Σ_c E_c ω_c` (‖ω_c‖₂ ≤ bound_c) from the
//! convergent series `Σ_k Σ_c ‖A^k E_c‖₂ bound_c`, with a rigorous tail:
//! once `q = ‖A^N‖₂ < 1`, the terms past N are at most `q/(1−q)` times the
//! first N. This is the tightest bound the certificate offers (no Lyapunov
//! conservatism), and what a simulation of the sampled loop should meet.

use nalgebra::DMatrix;
use serde::Serialize;

use super::CertError;
use crate::control::lyapunov::spectral_norm;

/// One disturbance channel: enters through `gain`, bounded by `bound` in ℓ2.
#[derive(Debug, Clone)]
pub struct Channel {
    /// n_e × n_c input matrix of the channel.
    pub gain: DMatrix<f64>,
    /// Per-sample bound on the channel's ‖ω_c‖₂.
    pub bound: f64,
}

/// Result of [`series_radius`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesBound {
    /// Upper bound on `sup_k ‖e_k‖₂` from `e_0 = 0` (ultimate bound for any `e_0`).
    pub radius: f64,
    /// Number of explicit terms N summed.
    pub terms: usize,
    /// `‖A^N‖₂`, the ratio of the geometric tail.
    pub tail_ratio: f64,
}

/// Stop summing once `‖A^N‖₂` falls below this (tail inflates the bound by ≤ 0.1 %).
pub const TAIL_TARGET: f64 = 1e-3;
/// Refuse to sum more terms than this (a nearly unstable `A`).
pub const MAX_TERMS: usize = 2_000_000;

/// Upper bound on the forced response of `e⁺ = A e + Σ E_c ω_c`.
pub fn series_radius(a: &DMatrix<f64>, channels: &[Channel]) -> Result<SeriesBound, CertError> {
    let n = a.nrows();
    let mut power = DMatrix::<f64>::identity(n, n);
    let mut sum = 0.0;
    for k in 0..MAX_TERMS {
        for ch in channels {
            sum += spectral_norm(&(&power * &ch.gain))? * ch.bound;
        }
        power = a * &power;
        let q = spectral_norm(&power)?;
        if q <= TAIL_TARGET {
            return Ok(SeriesBound {
                radius: sum / (1.0 - q),
                terms: k + 1,
                tail_ratio: q,
            });
        }
    }
    Err(CertError::SlowDecay { terms: MAX_TERMS })
}

/// Smallest k such that `‖A^j‖₂ · e0 ≤ allowance` for every `j ≥ k`: after k
/// steps the free response has used up at most `allowance` of the ball.
/// Uses `sup_{j≥k} ‖A^j‖ ≤ max_{k≤i<k+N} ‖A^i‖` where `‖A^N‖ ≤ 1`.
pub fn steps_to_enter(a: &DMatrix<f64>, e0: f64, allowance: f64) -> Result<usize, CertError> {
    if e0 <= allowance {
        return Ok(0);
    }
    let n = a.nrows();
    let mut norms = vec![1.0];
    let mut power = DMatrix::<f64>::identity(n, n);
    // First find N with ‖A^N‖ ≤ 1 (the period of the sup window).
    let mut window = None;
    while norms.len() < MAX_TERMS {
        power = a * &power;
        let q = spectral_norm(&power)?;
        norms.push(q);
        if window.is_none() && q <= 1.0 {
            window = Some(norms.len() - 1);
        }
        if let Some(w) = window {
            // Check every start k whose window [k, k+w) is fully known.
            let last = norms.len() - 1;
            if last + 1 >= w {
                let k = last + 1 - w;
                let ok = norms[k..k + w].iter().all(|&x| x * e0 <= allowance);
                if ok {
                    // Smallest such k: scan back while windows still pass.
                    let mut best = k;
                    while best > 0
                        && norms[best - 1..best - 1 + w]
                            .iter()
                            .all(|&x| x * e0 <= allowance)
                    {
                        best -= 1;
                    }
                    return Ok(best);
                }
            }
        }
    }
    Err(CertError::SlowDecay { terms: MAX_TERMS })
}
