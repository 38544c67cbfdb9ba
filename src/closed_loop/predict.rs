//! The dry run with `Bound`: the depth a loop consumes per sample and the
//! error it can accumulate, before anything is encrypted.

use super::error::LoopError;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::plan::Plan;
use super::run::run_set;
use crate::ckks::{Params, Trim};
use crate::flat::FlatSystem;
use crate::scalar::{Bound, FreshEncryption, NoiseModel, Predicted, Replies, Tightness};

/// What the dry run predicts.
#[derive(Debug, Clone, Default)]
pub struct Prediction {
    /// Levels one sample needs: the most any value the cloud returns
    /// consumed, plus one if it is a pending product.
    pub depth: usize,
    /// Largest error bound of any value the plant reads off a reply,
    /// decoded units, the flooding of the plan's decryption policy
    /// included (a value the plant sums from several decrypted lanes, as
    /// in the regions layout, carries each lane's).
    pub error: f64,
    /// Largest |value| + error bound of any value the cloud returns.
    pub magnitude: f64,
    /// Whether any value the cloud returns was rescaled (is below the top
    /// level): if none is, the chain needs capacity, not Δ-sized primes.
    pub rescales: bool,
    /// The replies' headers and high-probability error bounds, which the
    /// plant checks replies against and sizes the flooding by (the
    /// trimming included).
    pub replies: Replies,
    /// The low bits the cloud drops from every reply coefficient (relinearized
    /// replies only), chosen so the trimming's error is at most the reply's
    /// own high-probability noise: it at most doubles what the flooding
    /// must hide. `None` when replies travel untrimmed.
    pub reply_trim: Option<Trim>,
}

/// `plan`'s loop run with `Bound` values in the layout the encrypted run
/// takes: once with high-probability constants (the replies' noise
/// estimates), then worst case with the flooding they call for charged to
/// every decryption.
pub fn predict<Sys: FlatSystem>(system: &Sys, plan: &Plan) -> Result<Prediction, LoopError> {
    let mut likely = predict_with(system, plan, Tightness::HighProbability, 0.0)?;
    let reply_trim = reply_trim(plan, &likely.replies);
    let trimming = reply_trim.map_or(0.0, |(_, e)| e);
    likely.replies.add_error(trimming);
    let flooding = plan
        .config
        .decryption
        .added_error(plan.params.n(), likely.replies.max_bound());
    let worst = predict_with(system, plan, Tightness::WorstCase, flooding + trimming)?;
    Ok(Prediction {
        replies: likely.replies,
        reply_trim: reply_trim.map(|(t, _)| t),
        ..worst
    })
}

/// The trim of the regions layout's one relinearized reply: the largest
/// whose added error stays within the reply's high-probability noise, and
/// that error. Other layouts return pending tensors, which travel whole.
fn reply_trim(plan: &Plan, replies: &Replies) -> Option<(Trim, f64)> {
    // A fleet's replies travel whole: trimming would double the flooding
    // its largest lane calls for, and cost more time than the bytes it saves.
    plan.layout.groups()?;
    let [reply] = replies.as_slice() else {
        return None;
    };
    if reply.degree != 1 {
        return None;
    }
    let trim = Trim::for_budget(&plan.params, reply.level, reply.scale, reply.bound);
    (trim != Trim::NONE).then(|| (trim, trim.added_error(&plan.params, reply.scale).bound))
}

/// The noise model the worst-case dry run tracks under (decryption noise
/// not yet charged).
pub fn worst_case_model(params: &Params) -> Result<NoiseModel, LoopError> {
    Ok(NoiseModel::from_params_with(
        params,
        FreshEncryption::SecretKey,
        Tightness::WorstCase,
    )?)
}

/// One dry run of `plan` under `tightness`, `decryption_noise` charged to
/// every value the plant decrypts.
pub fn predict_with<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    tightness: Tightness,
    decryption_noise: f64,
) -> Result<Prediction, LoopError> {
    let model = NoiseModel::from_params_with(&plan.params, FreshEncryption::SecretKey, tightness)?
        .with_decryption_noise(decryption_noise);
    let mut domain = Predicted::with_lanes(model, plan.layout.lanes());
    let terms = plan.layout.reply_terms() as f64;
    let top = plan.params.max_level();
    let mut out = Prediction::default();
    let mut inspect = |reply: &[Bound]| {
        for b in reply {
            out.replies.observe(b);
            out.rescales |= b.level().map_or(true, |l| l < top);
            if let (Ok(l), Ok(e), Ok(m)) = (b.levels_needed(), b.decrypted_error(), b.magnitude()) {
                out.depth = out.depth.max(l);
                out.error = out.error.max(terms * e);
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
    // Every set of a fleet: the bounds are of the largest lane of any set.
    let planned = plan.planned();
    for set in plan.sets() {
        run_set(
            system,
            &planned,
            set,
            &mut domain,
            "bound",
            &mut scratch,
            &hidden,
            &mut inspect,
        )?;
    }
    Ok(out)
}
