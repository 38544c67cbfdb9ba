//! The dry run with `Bound`: the depth a loop consumes per sample and the
//! error it can accumulate, before anything is encrypted — and from the
//! depth, the CKKS parameters.

use super::cloud::Downlink;
use super::config::LoopConfig;
use super::error::LoopError;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::params::ParamsChoice;
use super::run::run;
use crate::ckks::Params;
use crate::ckks::ParamsLiteral;
use crate::flat::FlatSystem;
use crate::scalar::{Bound, FreshEncryption, NoiseModel, Predicted, Replies, Tightness};

/// What the dry run predicts.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// Levels one sample needs: the most any value the cloud returns
    /// consumed, plus one if it is a pending product.
    pub depth: usize,
    /// Largest error bound of any value the plant decrypts, decoded units,
    /// the flooding of `cfg.decryption` included.
    pub error: f64,
    /// Largest |value| + error bound of any value the cloud returns.
    pub magnitude: f64,
    /// The replies' headers and high-probability error bounds, which the
    /// plant checks replies against and sizes the flooding by.
    pub replies: Replies,
}

/// The loop run with `Bound` values under the noise model of `params`:
/// once with high-probability constants (the replies' noise estimates),
/// then worst case with the flooding they call for charged to every
/// decryption.
pub fn predict<Sys: FlatSystem>(
    system: &Sys,
    cfg: &LoopConfig,
    params: &Params,
) -> Result<Prediction, LoopError> {
    let likely = predict_with(system, cfg, params, Tightness::HighProbability, 0.0)?;
    let flooding = cfg
        .decryption
        .added_error(params.n(), likely.replies.max_bound());
    let worst = predict_with(system, cfg, params, Tightness::WorstCase, flooding)?;
    Ok(Prediction {
        replies: likely.replies,
        ..worst
    })
}

fn predict_with<Sys: FlatSystem>(
    system: &Sys,
    cfg: &LoopConfig,
    params: &Params,
    tightness: Tightness,
    decryption_noise: f64,
) -> Result<Prediction, LoopError> {
    let model = NoiseModel::from_params_with(params, FreshEncryption::SecretKey, tightness)
        .map_err(|e| LoopError::Crypto(e.to_string()))?
        .with_decryption_noise(decryption_noise);
    // The dry run takes the layout the encrypted run will take.
    let lanes = super::layout::lanes_for(
        cfg.pack_chains,
        system.info().orders,
        system.info().cloud_outputs.len(),
    );
    let mut domain = Predicted::with_lanes(model, lanes);
    let mut out = Prediction {
        depth: 0,
        error: 0.0,
        magnitude: 0.0,
        replies: Replies::default(),
    };
    let mut inspect = |d: &Downlink<Bound>| {
        for b in d.z_hat.iter().chain(&d.input) {
            out.replies.observe(b);
            if let (Ok(l), Ok(e), Ok(m)) = (b.levels_needed(), b.decrypted_error(), b.magnitude()) {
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
        cfg,
        &mut domain,
        "bound",
        &mut scratch,
        &hidden,
        &mut inspect,
    )?;
    Ok(out)
}

/// The parameters for `cfg`: one sample dry-run on a generous chain gives
/// the depth, then `choice` picks the ring for it. Returns them with the depth.
pub fn plan<Sys: FlatSystem>(
    system: &Sys,
    cfg: &LoopConfig,
    choice: ParamsChoice,
    log_scale: u32,
) -> Result<(Params, usize), LoopError> {
    let generous = Params::new(ParamsLiteral::for_depth(15, 12, log_scale))?;
    let one_sample = LoopConfig {
        horizon: cfg.period,
        ..cfg.clone()
    };
    let depth = predict(system, &one_sample, &generous)?.depth;
    Ok((choice.params(depth, log_scale)?, depth))
}
