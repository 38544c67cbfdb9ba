//! Checks of a flat system, run before anything is encrypted:
//!
//! - the flatness self-check: along random smooth flat-output trajectories
//!   (random jets), the state Φ(z̄) must satisfy the dynamics with the input
//!   Ψ(z̄), its flat outputs must be z, and the plant/cloud split of Ψ must
//!   reproduce Ψ. Derivatives are exact (jets), so residuals are rounding
//!   only. [`self_check`] measures, [`verify`] fails naming the equation;
//! - [`conditioning`]: the plant-side features at an estimate the observer
//!   will produce, with the gain from an estimate error to each feature
//!   (atan2(0, 0), a division by a state that is 0, are reported by name).

use super::{FlatError, FlatSystem};
use crate::flat::jet::{Jet, Real};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Worst residuals over the sampled points (relative to 1 + magnitude).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SelfCheck {
    /// Non-singular points checked.
    pub points: usize,
    /// max |d/dt Φ(z̄) − f(Φ(z̄), Ψ(z̄))| over jet coefficients.
    pub dynamics: f64,
    /// max |h(Φ(z̄)) − z| over jet coefficients.
    pub flat_outputs: f64,
    /// max |plant_input(cloud_input(features(z), v)) − Ψ(z̄)|.
    pub split: f64,
    /// The row with the largest residual of each kind (dynamics, flat
    /// map, split), and where: a wrong Φ shows in the dynamics first, so
    /// [`verify`] names the first kind that fails.
    pub worst_rows: Vec<WorstRow>,
}

/// The row of one kind of equation with the largest residual.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WorstRow {
    /// Which identity failed (dynamics, flat map, or the plant/cloud split
    /// of Ψ), so the error can name the row to fix.
    pub equation: Equation,
    /// Its residual, relative to 1 + magnitude.
    pub residual: f64,
    /// The Brunovsky state z where it was largest.
    pub at: Vec<f64>,
}

/// One equation the self-check verifies, by row and name.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum Equation {
    /// Row `row` of ẋ = f(x, u) along Φ and Ψ: d/dt of state `state`.
    Dynamics {
        /// Row of the dynamics (index of the state).
        row: usize,
        /// State name.
        state: &'static str,
    },
    /// h(Φ(z̄)) = z for flat output `output`.
    FlatOutput {
        /// Row of the flat map.
        row: usize,
        /// Flat output name.
        output: &'static str,
    },
    /// plant_input(cloud_input(features, v)) = Ψ for input `input`.
    Split {
        /// Row of Ψ.
        row: usize,
        /// Input name.
        input: &'static str,
    },
}

impl fmt::Display for Equation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Equation::Dynamics { row, state } => {
                write!(f, "dynamics row {row} (d{state}/dt = f_{row}(Φ, Ψ))")
            }
            Equation::FlatOutput { row, output } => {
                write!(f, "flat map row {row} ({output} = h_{row}(Φ))")
            }
            Equation::Split { row, input } => write!(
                f,
                "cloud/plant split row {row} (plant_input(cloud_input) = Ψ for {input})"
            ),
        }
    }
}

impl SelfCheck {
    /// The largest of the three residuals.
    pub fn worst(&self) -> f64 {
        self.dynamics.max(self.flat_outputs).max(self.split)
    }
}

/// The residual that [`verify`] tolerates: far above rounding in the jets
/// (≈ 1e-13 for the built-in systems), far below any modelling mistake.
pub const TOLERANCE: f64 = 1e-8;

/// Per-row residuals of two jet vectors (relative to 1 + |coefficient|).
fn residuals(a: &[Jet], b: &[Jet]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            x.coeffs()
                .iter()
                .zip(y.coeffs())
                .map(|(p, q)| (p - q).abs() / (1.0 + q.abs()))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Runs the self-check at `points` random non-singular points (seeded, so
/// reproducible). Fails only on errors of the maps themselves; see
/// [`verify`] for the check that fails on a residual.
pub fn self_check<Sys: FlatSystem>(
    sys: &Sys,
    points: usize,
    seed: u64,
) -> Result<SelfCheck, FlatError> {
    let info = sys.info();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut report = SelfCheck {
        points: 0,
        dynamics: 0.0,
        flat_outputs: 0.0,
        split: 0.0,
        worst_rows: Vec::new(),
    };
    let mut worst: [Option<WorstRow>; 3] = [None, None, None];
    for _ in 0..points.saturating_mul(20) {
        if report.points == points {
            break;
        }
        // Flat outputs zᵢ(t) as random jets of order γᵢ + 2.
        let outputs: Vec<Jet> = info
            .orders
            .iter()
            .map(|&g| Jet::from_coeffs((0..=g + 2).map(|_| rng.random_range(-1.0..1.0)).collect()))
            .collect();
        let mut z = Vec::new();
        let mut v = Vec::new();
        for (out, &g) in outputs.iter().zip(info.orders) {
            let mut d = out.clone();
            for _ in 0..g {
                z.push(d.clone());
                d = d.differentiate();
            }
            v.push(d);
        }
        let z_values: Vec<f64> = z.iter().map(Real::value).collect();
        let v_values: Vec<f64> = v.iter().map(Real::value).collect();
        if sys.singularity(&z_values).is_err() {
            continue;
        }
        let x = sys.state(&z)?;
        let u = sys.input(&z, &v)?;
        let x_dot: Vec<Jet> = x.iter().map(Jet::differentiate).collect();
        let dynamics = residuals(&x_dot, &sys.dynamics(&x, &u)?);
        let flat = residuals(&sys.flat_outputs(&x)?, &outputs);
        let features = sys.features(&z_values)?;
        let applied = sys.plant_input(&sys.cloud_input(&features, &v_values)?)?;
        let split: Vec<f64> = applied
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b.value()).abs() / (1.0 + b.value().abs()))
            .collect();
        let rows = dynamics
            .iter()
            .enumerate()
            .map(|(row, &r)| {
                (
                    Equation::Dynamics {
                        row,
                        state: info.states[row],
                    },
                    r,
                )
            })
            .chain(flat.iter().enumerate().map(|(row, &r)| {
                (
                    Equation::FlatOutput {
                        row,
                        output: info.flat_outputs[row],
                    },
                    r,
                )
            }))
            .chain(split.iter().enumerate().map(|(row, &r)| {
                (
                    Equation::Split {
                        row,
                        input: info.inputs.get(row).copied().unwrap_or(""),
                    },
                    r,
                )
            }));
        for (equation, r) in rows {
            // NaN counts as the worst residual there is.
            let r = if r.is_nan() { f64::INFINITY } else { r };
            let kind = match equation {
                Equation::Dynamics { .. } => 0,
                Equation::FlatOutput { .. } => 1,
                Equation::Split { .. } => 2,
            };
            if worst[kind].as_ref().is_none_or(|w| r > w.residual) {
                worst[kind] = Some(WorstRow {
                    equation,
                    residual: r,
                    at: z_values.clone(),
                });
            }
        }
        report.points += 1;
    }
    report.worst_rows = worst.into_iter().flatten().collect();
    let of = |i: usize| report.worst_rows.get(i).map_or(0.0, |w| w.residual);
    (report.dynamics, report.flat_outputs, report.split) = (of(0), of(1), of(2));
    if report.points < points {
        return Err(FlatError::TooSingular {
            system: info.name,
            found: report.points,
            wanted: points,
        });
    }
    Ok(report)
}

/// The self-check a plan runs: 32 seeded points, and an error naming the
/// equation, the state and the residual if any exceeds [`TOLERANCE`].
pub fn verify<Sys: FlatSystem>(sys: &Sys) -> Result<SelfCheck, FlatError> {
    verify_with(sys, 32, 0, TOLERANCE)
}

/// [`verify`] with the number of points, the seed and the tolerance.
pub fn verify_with<Sys: FlatSystem>(
    sys: &Sys,
    points: usize,
    seed: u64,
    tolerance: f64,
) -> Result<SelfCheck, FlatError> {
    let report = self_check(sys, points, seed)?;
    match report
        .worst_rows
        .iter()
        .find(|w| w.residual.is_nan() || w.residual > tolerance)
    {
        Some(w) => Err(FlatError::SelfCheckFailed {
            system: sys.info().name,
            equation: w.equation.clone(),
            residual: w.residual,
            tolerance,
            at: w.at.clone(),
        }),
        None => Ok(report),
    }
}

/// The relative size of the estimate perturbations [`conditioning`] probes
/// with: the order of a decrypted estimate's noise at the default parameters.
pub const PERTURBATION: f64 = 1e-7;

/// How strongly the features respond to an error in the estimate, at one
/// estimate: the largest gain |∂feature/∂ẑᵢ| and where.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Conditioning {
    /// The largest gain found (0 for a system without features).
    pub worst_gain: f64,
    /// The feature it belongs to (empty without features).
    pub feature: &'static str,
    /// The estimate component it is taken along (`z1'` is ż₁).
    pub estimate: String,
}

/// Names of the Brunovsky state's components: `z1`, `z1'`, `z1''`, …
pub fn brunovsky_names<Sys: FlatSystem>(sys: &Sys) -> Vec<String> {
    let info = sys.info();
    info.flat_outputs
        .iter()
        .zip(info.orders)
        .flat_map(|(z, &g)| (0..g).map(move |k| format!("{z}{}", "'".repeat(k))))
        .collect()
}

/// x̂ = Φ(ẑ) with the extension states replaced by the plant's values, as
/// the closed loop forms it.
fn plant_estimate<Sys: FlatSystem, R: Real>(
    sys: &Sys,
    z_hat: &[R],
    extension: &[(usize, R)],
) -> Result<Vec<R>, FlatError> {
    let mut x = sys.state_unchecked(z_hat)?;
    for (i, value) in extension {
        x[*i] = value.clone();
    }
    Ok(x)
}

/// The features at the estimate `z_hat` (with the plant's values
/// `extension` of the extension states, in `SystemInfo::extension` order),
/// and how strongly they respond to an error in it: every feature must be
/// finite, and its gain |Δfeature/Δẑᵢ| for a move of ±[`PERTURBATION`]·(1 + |ẑᵢ|)
/// along every component must be at most `max_gain`. Otherwise `Err(IllConditioned)` names the feature,
/// the state of x̂ responsible (the one a feature divides by when it is not
/// finite, else the one with the largest gain) and the estimate component.
///
/// Run it at the estimates the observer will produce in its first samples:
/// with the measured start ẑ(0) = (y(0), 0, …) and Euler, ż of a chain of
/// order γ ≥ 3 stays exactly 0 in sample 1, where encrypted noise makes
/// atan2(ż₂, ż₁) arbitrary.
pub fn conditioning<Sys: FlatSystem>(
    sys: &Sys,
    z_hat: &[f64],
    extension: &[f64],
    max_gain: f64,
) -> Result<Conditioning, FlatError> {
    let info = sys.info();
    super::check_len(
        info.name,
        "extension values",
        info.extension.len(),
        extension.len(),
    )?;
    super::check_len(info.name, "estimate z", info.states.len(), z_hat.len())?;
    let ext: Vec<usize> = info
        .extension
        .iter()
        .filter_map(|e| info.states.iter().position(|s| s == e))
        .collect();
    let ill = |feature: usize, state: usize, estimate: Option<String>, gain: f64| {
        FlatError::IllConditioned {
            system: info.name,
            feature: info.features[feature],
            state: info.states[state],
            estimate,
            gain,
        }
    };

    // Values: a feature that is not finite names the state it divides by
    // (the one whose small move makes it finite).
    let consts: Vec<(usize, f64)> = ext.iter().copied().zip(extension.iter().copied()).collect();
    let x = plant_estimate(sys, z_hat, &consts)?;
    let values = sys.state_features(&x)?;
    if let Some(k) = values.iter().position(|f| !f.is_finite()) {
        // A state of x̂ that is not finite itself, else the one whose small
        // move makes the feature finite.
        let culprit = (0..x.len())
            .find(|&j| !x[j].is_finite())
            .or_else(|| {
                (0..x.len()).find(|&j| {
                    let mut moved = x.clone();
                    moved[j] += 1e-3 * (1.0 + x[j].abs());
                    sys.state_features(&moved).is_ok_and(|f| f[k].is_finite())
                })
            })
            .unwrap_or(0);
        return Err(ill(k, culprit, None, f64::INFINITY));
    }

    // Gains: perturbations of ±δ along each estimate component, at the
    // scale of the noise a decrypted estimate carries, so a jump (atan2 at
    // (0, 0)) shows as a gain ≈ 1/δ and a smooth feature as its derivative.
    let names = brunovsky_names(sys);
    let mut report = Conditioning {
        worst_gain: 0.0,
        feature: info.features.first().copied().unwrap_or(""),
        estimate: names.first().cloned().unwrap_or_default(),
    };
    for (i, name) in names.iter().enumerate() {
        let delta = PERTURBATION * (1.0 + z_hat[i].abs());
        for sign in [1.0, -1.0] {
            let mut z = z_hat.to_vec();
            z[i] += sign * delta;
            let moved = plant_estimate(sys, &z, &consts)?;
            let features = sys.state_features(&moved)?;
            for (k, f) in features.iter().enumerate() {
                let gain = (f - values[k]).abs() / delta;
                let gain = if gain.is_finite() {
                    gain
                } else {
                    f64::INFINITY
                };
                if gain > max_gain {
                    // The state of x̂ that moved most (relative to its size).
                    let moves = |j: &usize| {
                        let d = (moved[*j] - x[*j]).abs() / (1.0 + x[*j].abs());
                        if d.is_finite() { d } else { f64::INFINITY }
                    };
                    let state = (0..x.len())
                        .filter(|j| !ext.contains(j))
                        .max_by(|a, b| moves(a).total_cmp(&moves(b)))
                        .unwrap_or(0);
                    return Err(ill(k, state, Some(name.clone()), gain));
                }
                if gain > report.worst_gain {
                    report = Conditioning {
                        worst_gain: gain,
                        feature: info.features[k],
                        estimate: name.clone(),
                    };
                }
            }
        }
    }
    Ok(report)
}
