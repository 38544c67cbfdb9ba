//! Reference trajectories of the flat outputs, written once as functions of
//! time over [`Real`]; evaluated on a jet they give every derivative up to
//! z^(γ) exactly (the Brunovsky reference z_ref and v_ref of the paper).

use super::FlatError;
use crate::control::Chains;
use crate::flat::jet::{Jet, Real};

/// A planar or general flat-output trajectory.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Reference {
    /// (cx + r sin ωt, cy − r cos ωt). The paper's unit circle is
    /// center (0, 0), radius 1, rate 1: z₁ = (sin t, cos t), z₂ = (−cos t, sin t).
    Circle {
        /// Center (cx, cy).
        center: [f64; 2],
        /// Radius r.
        radius: f64,
        /// Angular rate ω (rad/s).
        rate: f64,
    },
    /// Lemniscate of Gerono (cx + a sin ωt, cy + (a/2) sin 2ωt); its speed never vanishes.
    FigureEight {
        /// Center (cx, cy).
        center: [f64; 2],
        /// Half-width a.
        size: f64,
        /// Rate ω (rad/s).
        rate: f64,
    },
    /// From `from` (at rest) to `to` (at rest) over [start, start + duration],
    /// along the smoothstep of degree 2s + 1 (derivatives 1..=s vanish at both ends).
    RestToRest {
        /// Start point (one entry per flat output).
        from: Vec<f64>,
        /// End point.
        to: Vec<f64>,
        /// Start time.
        start: f64,
        /// Duration (> 0).
        duration: f64,
        /// s: use the largest γᵢ so that v_ref is continuous.
        smoothness: usize,
    },
}

/// The Brunovsky reference at one time: what the plant encrypts for the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSample {
    /// z_ref stacked like the Brunovsky state.
    pub z_ref: Vec<f64>,
    /// v_ref,i = z_ref,i^(γᵢ).
    pub v_ref: Vec<f64>,
}

/// Coefficients a₀..a_{2s+1} of the smoothstep S(τ) = τ^{s+1} Σₖ C(s+k,k) C(2s+1,s−k) (−τ)ᵏ.
fn smoothstep_coeffs(s: usize) -> Vec<f64> {
    let binom =
        |n: usize, k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
    let mut a = vec![0.0; 2 * s + 2];
    for k in 0..=s {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        a[s + 1 + k] = sign * binom(s + k, k) * binom(2 * s + 1, s - k);
    }
    a
}

impl Reference {
    /// The paper's reference: the unit circle at 1 rad/s.
    pub fn paper_circle() -> Self {
        Reference::Circle {
            center: [0.0, 0.0],
            radius: 1.0,
            rate: 1.0,
        }
    }

    /// Number of flat outputs it describes.
    pub fn dim(&self) -> usize {
        match self {
            Reference::Circle { .. } | Reference::FigureEight { .. } => 2,
            Reference::RestToRest { from, .. } => from.len(),
        }
    }

    /// Refuses parameters that would give NaN.
    pub fn validate(&self) -> Result<(), FlatError> {
        let bad = |reason: &str| {
            Err(FlatError::BadReference {
                reason: reason.into(),
            })
        };
        let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
        match self {
            Reference::Circle {
                center,
                radius,
                rate,
            }
            | Reference::FigureEight {
                center,
                size: radius,
                rate,
            } => {
                if !finite(&[center[0], center[1], *radius, *rate]) {
                    return bad("non-finite parameter");
                }
            }
            Reference::RestToRest {
                from,
                to,
                start,
                duration,
                ..
            } => {
                if from.len() != to.len() || from.is_empty() {
                    return bad("from and to need the same non-zero length");
                }
                if !(finite(from)
                    && finite(to)
                    && start.is_finite()
                    && *duration > 0.0
                    && duration.is_finite())
                {
                    return bad("needs finite points and start, and a positive finite duration");
                }
            }
        }
        Ok(())
    }

    /// The flat outputs at time `t` (a jet in t gives their derivatives).
    pub fn at<R: Real>(&self, t: R) -> Vec<R> {
        match self {
            Reference::Circle {
                center,
                radius,
                rate,
            } => {
                let phase = t * *rate;
                vec![
                    phase.clone().sin() * *radius + center[0],
                    -(phase.cos() * *radius) + center[1],
                ]
            }
            Reference::FigureEight { center, size, rate } => {
                let phase = t * *rate;
                vec![
                    phase.clone().sin() * *size + center[0],
                    (phase * 2.0).sin() * (size / 2.0) + center[1],
                ]
            }
            Reference::RestToRest {
                from,
                to,
                start,
                duration,
                smoothness,
            } => {
                let tau = (t.clone() - *start) / *duration;
                let zero = t * 0.0;
                let s = if tau.value() <= 0.0 {
                    zero
                } else if tau.value() >= 1.0 {
                    zero + 1.0
                } else {
                    let a = smoothstep_coeffs(*smoothness);
                    a.iter().rev().fold(zero, |acc, c| acc * tau.clone() + *c)
                };
                from.iter()
                    .zip(to)
                    .map(|(p, q)| s.clone() * (q - p) + *p)
                    .collect()
            }
        }
    }

    /// z_ref and v_ref at time `t` for the given chains (exact derivatives).
    pub fn sample(&self, t: f64, chains: &Chains) -> Result<ReferenceSample, FlatError> {
        self.validate()?;
        if chains.count() != self.dim() {
            return Err(FlatError::BadReference {
                reason: format!(
                    "describes {} flat outputs, the system has {}",
                    self.dim(),
                    chains.count()
                ),
            });
        }
        let order = chains.orders().iter().copied().max().unwrap_or(0);
        let jets = self.at(Jet::variable(t, order));
        let mut out = ReferenceSample {
            z_ref: Vec::with_capacity(chains.dim()),
            v_ref: Vec::new(),
        };
        for (jet, &g) in jets.iter().zip(chains.orders()) {
            // The expansion holds every derivative up to `order` ≥ g.
            out.z_ref
                .extend((0..g).map(|k| jet.derivative(k).unwrap_or(f64::NAN)));
            out.v_ref.push(jet.derivative(g).unwrap_or(f64::NAN));
        }
        Ok(out)
    }
}
