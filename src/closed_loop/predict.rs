//! The dry run with `Bound`: the depth a loop consumes per sample and the
//! error it can accumulate, before anything is encrypted.

use super::cloud::Downlink;
use super::error::LoopError;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::plan::Plan;
use super::run::run;
use crate::flat::FlatSystem;
use crate::scalar::{Bound, Predicted};

/// What the dry run predicts.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Prediction {
    /// Levels one sample needs: the most any value the cloud returns
    /// consumed, plus one if it is a pending product.
    pub depth: usize,
    /// Largest error bound of any value the cloud returns, decoded units.
    pub error: f64,
    /// Largest |value| + error bound of any value the cloud returns.
    pub magnitude: f64,
}

/// `plan`'s loop run with `Bound` values under its noise model, in the
/// layout the encrypted run takes.
pub fn predict<Sys: FlatSystem>(system: &Sys, plan: &Plan) -> Result<Prediction, LoopError> {
    let mut domain = Predicted::with_lanes(plan.noise.clone(), plan.lanes);
    let mut out = Prediction::default();
    let mut inspect = |d: &Downlink<Bound>| {
        for b in d.z_hat.iter().chain(&d.input) {
            if let (Ok(l), Ok(e), Ok(m)) = (b.levels_needed(), b.error(), b.magnitude()) {
                out.depth = out.depth.max(l);
                out.error = out.error.max(e);
                out.magnitude = out.magnitude.max(m + e);
            }
        }
    };
    let info = system.info();
    let mut scratch = Recording::new(
        info.states.iter().copied(),
        info.states.iter().copied(),
        info.inputs.iter().copied(),
    )?;
    let hidden = Progress::new(0, "", true);
    run(
        system,
        plan,
        &mut domain,
        "bound",
        &mut scratch,
        &hidden,
        &mut inspect,
    )?;
    Ok(out)
}
