//! The flatness self-check: along random smooth flat-output trajectories
//! (random jets), the state Φ(z̄) must satisfy the dynamics with the input
//! Ψ(z̄), its flat outputs must be z, and the plant/cloud split of Ψ must
//! reproduce Ψ. Derivatives are exact (jets), so residuals are rounding only.

use super::{FlatError, FlatSystem};
use crate::flat::jet::{Jet, Real};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
}

impl SelfCheck {
    /// The largest of the three residuals.
    pub fn worst(&self) -> f64 {
        self.dynamics.max(self.flat_outputs).max(self.split)
    }
}

fn residual(a: &[Jet], b: &[Jet]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            x.coeffs()
                .iter()
                .zip(y.coeffs())
                .map(|(p, q)| (p - q).abs() / (1.0 + q.abs()))
        })
        .fold(0.0, f64::max)
}

/// Runs the self-check at `points` random non-singular points (seeded, so
/// reproducible). Fails only on errors of the maps themselves.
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
    };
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
        report.dynamics = report
            .dynamics
            .max(residual(&x_dot, &sys.dynamics(&x, &u)?));
        report.flat_outputs = report
            .flat_outputs
            .max(residual(&sys.flat_outputs(&x)?, &outputs));
        let features = sys.features(&z_values)?;
        let applied = sys.plant_input(&sys.cloud_input(&features, &v_values)?)?;
        let split = applied
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b.value()).abs() / (1.0 + b.value().abs()))
            .fold(0.0, f64::max);
        report.split = report.split.max(split);
        report.points += 1;
    }
    if report.points < points {
        return Err(FlatError::TooSingular {
            system: info.name,
            found: report.points,
            wanted: points,
        });
    }
    Ok(report)
}
