//! The practical-stability certificate of Theorem 2: from chain orders,
//! gains and disturbance bounds, the Lyapunov matrix of the observer-based
//! error system, the ultimate radius the encrypted loop is guaranteed to
//! enter (continuous time as in the paper, and for the sampled loop that is
//! actually run), and when it enters it. `flatcrypt certify` prints it.
//!
//! Everything is computed from plain numbers (no dependency on how the gains
//! were designed or how the cloud code is written); a lead who has the real
//! cloud step can pass its discrete error matrix `A_d` instead of ours.
//! Derivation and reading of the paper: docs/certificate.md.

pub mod brunovsky;
pub mod continuous;
pub mod disturbance;
mod error;
mod input;
pub mod mismatch;
pub mod sampled;
pub mod series;
mod text;

use nalgebra::DMatrix;
use serde::Serialize;

pub use brunovsky::{ChainSystem, chain_system, error_matrix};
pub use continuous::{ContinuousBound, convolution_radius, lyapunov_bound};
pub use disturbance::{DeltaBreakdown, Disturbance, PaperConstants, paper_delta};
pub use error::CertError;
pub use input::{CertificateInput, ReferenceBound, SampledInput, SampledNoise};
pub use mismatch::{LoopMismatch, MismatchBound, mismatch_radius};
pub use sampled::{
    DiscreteLyapunovBound, Integrator, SampledErrorSystem, discrete_lyapunov_bound,
    increment_matrix, reference_hold_mismatch, sampled_error_system, zoh_chains,
};
pub use series::{Channel, SeriesBound, series_radius, steps_to_enter};

use crate::control::lyapunov::{
    dlyap, eigenvalues, lyap, require_hurwitz, require_schur, symmetric_extremes,
};
use disturbance::nonneg;
use error::at;

/// The certificate for the sampled loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledCertificate {
    /// Sampling period T the matrices are built for.
    pub period: f64,
    /// The cloud's observer scheme (shapes the noise gains).
    pub integrator: Integrator,
    /// Whether `a_d` was built here or given by the caller.
    pub a_d_given: bool,
    /// Row-major discrete error matrix.
    pub a_d: Vec<Vec<f64>>,
    /// Spectral radius of `A_d` (< 1).
    pub spectral_radius: f64,
    /// Smallest eigenvalue of the discrete Lyapunov matrix P_d.
    pub p_lambda_min: f64,
    /// Largest eigenvalue of P_d (sets the contraction rate ρ).
    pub p_lambda_max: f64,
    /// Backward error of the `dlyap` solve (refused above 1e-8).
    pub dlyap_residual: f64,
    /// The per-sample noise bounds the radii are computed from.
    pub noise_bounds: SampledNoise,
    /// Σ_c ‖E_c‖ bound_c over the noise channels: bound on ‖w_noise‖ per sample.
    pub delta_noise: f64,
    /// Same for the reference-driven channels (0 without [`ReferenceBound`]).
    pub delta_reference: f64,
    /// Lyapunov radius for δ_d = delta_noise + delta_reference.
    pub lyapunov: DiscreteLyapunovBound,
    /// Series radius of the noise channels alone (encrypted − clear loop).
    pub radius_noise: SeriesBound,
    /// Series radius of the reference channels alone (clear loop − reference).
    pub radius_reference: f64,
    /// Series radius of everything: `radius_noise + radius_reference`.
    pub radius: f64,
    /// The loop that runs (input map with estimated states), linearized
    /// along the reference, when its mismatch was given.
    pub loop_mismatch: Option<MismatchBound>,
    /// Free-response allowance of the entry time, relative to the radius.
    pub margin: f64,
    /// Samples after which `‖e_k‖ ≤ (1+margin)·radius`.
    pub samples_to_enter: Option<u64>,
    /// `samples_to_enter · T`.
    pub time_to_enter: Option<f64>,
}

/// The practical-stability certificate (Theorem 2), ready for JSON or text.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Certificate {
    /// Chain orders γᵢ the certificate is for.
    pub orders: Vec<usize>,
    /// Row-major `A_e = [[A−BK, BK], [0, A−LC]]`, `e = (z − z_ref, z − ẑ)`.
    pub a_e: Vec<Vec<f64>>,
    /// Row-major `P`, `A_eᵀP + PA_e = −I`.
    pub p: Vec<Vec<f64>>,
    /// Backward error of the `lyap` solve (refused above 1e-8).
    pub lyapunov_residual: f64,
    /// Eigenvalues of `A_e` as (re, im).
    pub eigenvalues: Vec<(f64, f64)>,
    /// λ_P⁻, smallest eigenvalue of P.
    pub lambda_min: f64,
    /// λ_P⁺, largest eigenvalue of P.
    pub lambda_max: f64,
    /// The continuous disturbance bound δ.
    pub delta: f64,
    /// The intermediates of (22)–(25), when δ came from them.
    pub delta_breakdown: Option<DeltaBreakdown>,
    /// Eq. (28) in full for the chosen λ.
    pub continuous: ContinuousBound,
    /// `continuous.radius`.
    pub radius_continuous: f64,
    /// `δ ∫‖e^{A_e s}‖ds`: the sharp continuous radius.
    pub radius_continuous_convolution: f64,
    /// `continuous.time_to_enter`.
    pub time_to_enter_continuous: f64,
    /// The sampled loop's certificate, when it was asked for.
    pub sampled: Option<SampledCertificate>,
    /// `sampled.radius`: the flat-input model of the sampled loop (the plant
    /// realizes v exactly).
    pub radius_sampled: Option<f64>,
    /// `sampled.loop_mismatch.radius`: the loop that runs, the input map's
    /// dependence on the estimate included (linearized along the reference).
    pub radius_loop: Option<f64>,
    /// `sampled.spectral_radius`.
    pub spectral_radius_discrete: Option<f64>,
    /// max ‖dΦ‖₂ along the reference: the local Lipschitz constant of the
    /// flatness map z ↦ x (the paper's 1/|dΘ|), when a system is known.
    pub flatness_lipschitz: Option<f64>,
    /// The radius r in the system's own state: `flatness_lipschitz ×
    /// radius_loop` (or `radius_sampled` without a loop mismatch; first
    /// order in the radius).
    pub radius_state: Option<f64>,
    /// What the numbers rely on, in words.
    pub assumptions: Vec<String>,
}

impl Certificate {
    /// Human-readable rendering for `flatcrypt certify`.
    pub fn to_text(&self) -> String {
        text::render(self)
    }
}

/// Issues the certificate, or says precisely why it cannot.
pub fn certify(input: &CertificateInput) -> Result<Certificate, CertError> {
    let sys = chain_system(&input.orders, &input.feedback_gains, &input.observer_gains)?;
    let e0 = nonneg("initial_error", input.initial_error)?;
    let (delta, delta_breakdown) = match &input.disturbance {
        Disturbance::Direct { delta } => (nonneg("delta", *delta)?, None),
        Disturbance::Paper(c) => {
            let b = paper_delta(c, &sys)?;
            (b.delta, Some(b))
        }
    };
    let a_e = error_matrix(&sys);
    require_hurwitz(&a_e).map_err(at("A_e"))?;
    let n_e = a_e.nrows();
    let sol = lyap(&a_e, &DMatrix::identity(n_e, n_e)).map_err(at("A_e"))?;
    let (lambda_min, lambda_max) = symmetric_extremes(&sol.p).map_err(at("P"))?;
    let continuous = lyapunov_bound(lambda_min, lambda_max, delta, input.lambda, e0)?;
    // The convolution radius sums e^{A_e h} over steps h ∝ 1/‖A_e‖: for a
    // wide spectrum (high-order chains with large gains) that takes too many
    // terms, and the Lyapunov radius stands in for it (said in the assumptions).
    let convolution = convolution_radius(&a_e, delta);
    let radius_continuous_convolution = *convolution.as_ref().unwrap_or(&continuous.radius);
    let eig = eigenvalues(&a_e).map_err(at("A_e"))?;
    let sampled = match &input.sampled {
        Some(s) => Some(certify_sampled(&sys, s, e0)?),
        None => None,
    };
    Ok(Certificate {
        orders: input.orders.clone(),
        a_e: rows(&a_e),
        p: rows(&sol.p),
        lyapunov_residual: sol.relative_residual,
        eigenvalues: eig.iter().map(|l| (l.re, l.im)).collect(),
        lambda_min,
        lambda_max,
        delta,
        delta_breakdown,
        radius_continuous: continuous.radius,
        time_to_enter_continuous: continuous.time_to_enter,
        continuous,
        radius_continuous_convolution,
        radius_sampled: sampled.as_ref().map(|s| s.radius),
        radius_loop: sampled
            .as_ref()
            .and_then(|s| s.loop_mismatch.map(|m| m.radius)),
        flatness_lipschitz: None,
        radius_state: None,
        spectral_radius_discrete: sampled.as_ref().map(|s| s.spectral_radius),
        assumptions: {
            let mut a = text::assumptions(input);
            if let Err(e) = &convolution {
                a.push(format!("convolution radius not computed ({e}); the Lyapunov radius is reported in its place"));
            }
            a
        },
        sampled,
    })
}

fn certify_sampled(
    sys: &ChainSystem,
    s: &SampledInput,
    e0: f64,
) -> Result<SampledCertificate, CertError> {
    let built = sampled_error_system(sys, s.period, &s.integrator)?;
    let n_e = built.a_d.nrows();
    let a_d = match &s.a_d {
        Some(m) => matrix("a_d", m, n_e, n_e)?,
        None => built.a_d.clone(),
    };
    let margin = nonneg("margin", s.margin)?;
    let noise = match &s.noise {
        SampledNoise::Channels { v, z, y } => vec![
            Channel {
                gain: built.gain_v.clone(),
                bound: nonneg("noise.v", *v)?,
            },
            Channel {
                gain: built.gain_z.clone(),
                bound: nonneg("noise.z", *z)?,
            },
            Channel {
                gain: built.gain_y.clone(),
                bound: nonneg("noise.y", *y)?,
            },
        ],
        SampledNoise::Direct { delta, gain } => {
            let g = match gain {
                Some(g) => {
                    let cols = g.first().map_or(0, Vec::len);
                    matrix("noise.gain", g, n_e, cols)?
                }
                None => DMatrix::identity(n_e, n_e),
            };
            vec![Channel {
                gain: g,
                bound: nonneg("noise.delta", *delta)?,
            }]
        }
    };
    let n = sys.state_dim();
    let reference = match &s.reference {
        Some(r) => {
            let mut hold = DMatrix::zeros(n_e, n);
            hold.view_mut((0, 0), (n, n))
                .copy_from(&DMatrix::identity(n, n));
            vec![
                Channel {
                    gain: built.gain_reference.clone(),
                    bound: nonneg("reference.z_ref", r.z_ref)?
                        .hypot(nonneg("reference.v_ref", r.v_ref)?),
                },
                Channel {
                    gain: hold,
                    bound: reference_hold_mismatch(
                        &sys.orders,
                        s.period,
                        nonneg("reference.v_ref_rate", r.v_ref_rate)?,
                    ),
                },
            ]
        }
        None => Vec::new(),
    };
    let spectral_radius = require_schur(&a_d).map_err(at("A_d"))?;
    let sol = dlyap(&a_d, &DMatrix::identity(n_e, n_e)).map_err(at("A_d"))?;
    let (p_lambda_min, p_lambda_max) = symmetric_extremes(&sol.p).map_err(at("P_d"))?;
    let delta_noise = channel_sum(&noise)?;
    let delta_reference = channel_sum(&reference)?;
    let lyapunov = discrete_lyapunov_bound(
        p_lambda_min,
        p_lambda_max,
        delta_noise + delta_reference,
        e0,
        margin,
    )?;
    let radius_noise = series_radius(&a_d, &noise)?;
    let radius_reference = if reference.is_empty() {
        0.0
    } else {
        series_radius(&a_d, &reference)?.radius
    };
    let radius = radius_noise.radius + radius_reference;
    let loop_mismatch = match (&s.mismatch, &s.noise) {
        (None, _) => None,
        (Some(m), SampledNoise::Channels { v, .. }) => Some(mismatch_radius(
            &a_d,
            m,
            &noise,
            (*v, sys.orders.len()),
            radius_noise.radius,
        )?),
        (Some(_), SampledNoise::Direct { .. }) => return Err(CertError::MismatchNeedsChannels),
    };
    let allowance = margin * radius;
    let samples_to_enter = if e0 <= allowance {
        Some(0)
    } else if allowance == 0.0 {
        None
    } else {
        Some(steps_to_enter(&a_d, e0, allowance)? as u64)
    };
    Ok(SampledCertificate {
        period: s.period,
        integrator: s.integrator.clone(),
        a_d_given: s.a_d.is_some(),
        a_d: rows(&a_d),
        spectral_radius,
        p_lambda_min,
        p_lambda_max,
        dlyap_residual: sol.relative_residual,
        noise_bounds: s.noise.clone(),
        delta_noise,
        delta_reference,
        lyapunov,
        radius_noise,
        radius_reference,
        radius,
        loop_mismatch,
        margin,
        samples_to_enter,
        time_to_enter: samples_to_enter.map(|k| k as f64 * s.period),
    })
}

fn channel_sum(channels: &[Channel]) -> Result<f64, CertError> {
    let mut sum = 0.0;
    for c in channels {
        sum += crate::control::lyapunov::spectral_norm(&c.gain)? * c.bound;
    }
    Ok(sum)
}

/// Row-major copy, the layout the JSON certificate uses.
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// A checked `rows × cols` matrix from row-major data.
pub fn matrix(
    what: &'static str,
    data: &[Vec<f64>],
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, CertError> {
    let got_cols = data.first().map_or(0, Vec::len);
    if data.len() != rows || data.iter().any(|r| r.len() != cols) {
        return Err(CertError::Shape {
            what,
            rows: data.len(),
            cols: got_cols,
            expected_rows: rows,
            expected_cols: cols,
        });
    }
    if !data.iter().flatten().all(|x| x.is_finite()) {
        return Err(CertError::NonFinite { what });
    }
    Ok(DMatrix::from_fn(rows, cols, |i, j| data[i][j]))
}
