//! A loop planned once, run many times.
//!
//! [`Plan::new`] turns a flat system and the user's choices into everything a
//! run needs, each computed exactly once: the gains (designed from poles or
//! given), the step gains with T and the integrator folded in, the slot
//! layout, the depth one sample consumes (a one-sample `Bound` dry run on a
//! generous chain), the CKKS parameters for that depth (a loop that never
//! rescales gets a capacity chain sized by the values its dry run bounds),
//! their noise model, and the `Bound` prediction over the whole horizon. `simulate`, `certify` and the
//! network programs all start from a `Plan`; [`Plan::public`] is the part a
//! plant may tell a cloud.

use super::config::{LoopConfig, default_poles};
use super::error::LoopError;
use super::fleet::Fleet;
use super::layout::Layout;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::params::{Chain, ParamsChoice};
use super::predict::{Prediction, predict, predict_with, worst_case_model};
use super::run::run;
use crate::ckks::{BASE_MAGNITUDE_BITS, DEFAULT_LOG_SCALE, HEADROOM_BITS, Params, ParamsLiteral};
use crate::control::{ChainPoles, Chains, CloudGains, Gains, Integrator};
use crate::flat::FlatSystem;
use crate::scalar::{Clear, Encrypted, NoiseModel, Tightness};
use serde::{Deserialize, Serialize};

/// Where the loop's gains come from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Design {
    /// The default poles of each chain's order (the paper's −1, −3 feedback
    /// and −4, −6 observer for order 2; see [`default_poles`]).
    #[default]
    DefaultPoles,
    /// Poles per chain; a single entry is used for every chain.
    Poles(Vec<ChainPoles>),
    /// Explicit K and L per chain (from `place`, `acker`, `lqr` or by hand).
    Gains(Gains<f64>),
}

impl Design {
    /// The gains of every chain of `chains`.
    pub fn gains(&self, chains: &Chains) -> Result<Gains<f64>, LoopError> {
        let gains = match self {
            Design::DefaultPoles => {
                let poles: Vec<ChainPoles> =
                    chains.orders().iter().map(|&g| default_poles(g)).collect();
                Gains::per_chain(chains, &poles)?
            }
            Design::Poles(poles) if poles.len() == 1 => Gains::uniform(chains, &poles[0])?,
            Design::Poles(poles) => Gains::per_chain(chains, poles)?,
            Design::Gains(g) => g.clone(),
        };
        check_gain_lengths(&gains, chains)?;
        Ok(gains)
    }
}

fn check_gain_lengths(gains: &Gains<f64>, chains: &Chains) -> Result<(), LoopError> {
    let wrong = |what, expected, got| {
        LoopError::Control(crate::control::ControlError::Dimension {
            what,
            expected,
            got,
        })
    };
    if gains.chains.len() != chains.count() {
        return Err(wrong(
            "gains (one per chain)",
            chains.count(),
            gains.chains.len(),
        ));
    }
    for (g, &order) in gains.chains.iter().zip(chains.orders()) {
        if g.k.len() != order {
            return Err(wrong("feedback gain K (chain order)", order, g.k.len()));
        }
        if g.l.len() != order {
            return Err(wrong("observer gain L (chain order)", order, g.l.len()));
        }
        if let Some(bad) = g.k.iter().chain(&g.l).find(|x| !x.is_finite()) {
            return Err(LoopError::NonFiniteGain { value: *bad });
        }
    }
    Ok(())
}

/// How the CKKS parameters are chosen: the ring and the scale, one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CkksOptions {
    /// The ring (the paper's N = 2^14, or the smallest secure one).
    pub ring: ParamsChoice,
    /// log2 of the scale Δ (and of the size of the scaling primes).
    pub log_scale: u32,
}

impl Default for CkksOptions {
    fn default() -> Self {
        CkksOptions {
            ring: ParamsChoice::Seed,
            log_scale: DEFAULT_LOG_SCALE,
        }
    }
}

/// Everything a user chooses about a loop.
#[derive(Debug, Clone, Default)]
pub struct PlanOptions {
    /// Horizon, period, integrator, reference, initial state, ...
    pub config: LoopConfig,
    /// Where the gains come from.
    pub design: Design,
    /// CKKS ring and scale.
    pub ckks: CkksOptions,
    /// Robots of one system in the same ciphertexts (one by default).
    pub fleet: Fleet,
}

/// Bits a capacity chain fitted to the dry run keeps between Q/2 and the
/// largest value·scale of a reply that dry run bounds (a factor 8): for what
/// a dry run over the planned horizon does not see, such as an endless
/// run's later samples. The generic chain keeps the encoder's
/// [`HEADROOM_BITS`] above |value| < 2^[`BASE_MAGNITUDE_BITS`] instead.
pub const FIT_MARGIN_BITS: f64 = 3.0;

/// A planned loop: computed once, shared by every run of every mode.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The system's name.
    pub system: &'static str,
    /// The loop options it was planned for.
    pub config: LoopConfig,
    /// K and L of every chain (design time).
    pub gains: Gains<f64>,
    /// The gains of one sample of the chosen integrator (T folded in).
    pub step_gains: CloudGains<f64>,
    /// Where an encrypted run's (and its dry run's) values sit.
    pub layout: Layout,
    /// Levels one sample consumes.
    pub depth: usize,
    /// The CKKS parameters for that depth.
    pub params: Params,
    /// The worst-case noise model of `params` (fresh symmetric encryption).
    pub noise: NoiseModel,
    /// The `Bound` dry run over the whole horizon at `params` (every
    /// robot of a fleet: the largest lane of every set).
    pub prediction: Prediction,
    /// The robots, their references and initial states.
    pub fleet: Fleet,
}

impl Plan {
    /// Plans `system`'s loop under `opts`.
    pub fn new<Sys: FlatSystem>(system: &Sys, opts: &PlanOptions) -> Result<Plan, LoopError> {
        let cfg = &opts.config;
        let finite_positive = |x: f64| x > 0.0 && x.is_finite();
        if !(finite_positive(cfg.period) && (finite_positive(cfg.horizon) || cfg.is_endless())) {
            return Err(LoopError::BadTiming {
                horizon: cfg.horizon,
                period: cfg.period,
            });
        }
        // Loud failures first: Φ and Ψ must satisfy the dynamics (the
        // error names the equation and the state).
        crate::flat::check::verify(system)?;
        let info = system.info();
        let chains = info.chains()?;
        let gains = opts.design.gains(&chains)?;
        let step_gains = CloudGains::design(&chains, &gains, cfg.period, cfg.integrator)?;
        let fleet = opts.fleet.clone();
        if fleet.robots == 0 {
            return Err(LoopError::NoRobots);
        }
        fleet.check_record()?;
        let layout = if fleet.robots > 1 {
            Layout::fleet(info.orders).ok_or_else(|| LoopError::FleetOrders {
                orders: info.orders.to_vec(),
            })?
        } else {
            Layout::choose(
                cfg.packing,
                info.orders,
                info.cloud_outputs.len(),
                cfg.encrypted_gains,
            )
        };

        // The depth: one sample dry-run on a chain deep enough for any loop.
        let generous = Params::new(ParamsLiteral::for_depth(15, 12, opts.ckks.log_scale))?;
        let mut plan = Plan {
            system: info.name,
            config: LoopConfig {
                horizon: cfg.period,
                ..cfg.clone()
            },
            gains,
            step_gains,
            layout,
            depth: 0,
            noise: noise_model(&generous)?,
            params: generous,
            prediction: Prediction::default(),
            // One robot for the depth: every robot runs the same circuit.
            fleet: Fleet::default(),
        };
        let sample = predict_with(system, &plan, Tightness::WorstCase, 0.0)?;
        plan.depth = sample.depth;
        plan.config = cfg.clone();
        check_conditioning(system, &plan)?;
        plan.fleet = fleet;

        // Then the parameters for that depth, and the whole horizon's bound.
        // A capacity chain is first sized for the generic |value| < 2^4 with
        // the encoder's headroom, then for the values that dry run bounds
        // with FIT_MARGIN_BITS, if that takes fewer bits and the fitted
        // chain's own dry run keeps the margin.
        let guess = if sample.rescales {
            Chain::Rescaling
        } else {
            Chain::Pending {
                value_bits: (BASE_MAGNITUDE_BITS + HEADROOM_BITS) as f64,
            }
        };
        let plan = plan.on_chain(system, opts.ckks, guess)?;
        let Some(bits) = plan.value_bits() else {
            return Ok(plan);
        };
        let fit = Chain::Pending {
            value_bits: bits + FIT_MARGIN_BITS,
        };
        match plan.clone().on_chain(system, opts.ckks, fit) {
            Ok(fitted)
                if fitted.params.q().len() < plan.params.q().len()
                    && fitted.margin_bits().is_some_and(|m| m >= FIT_MARGIN_BITS) =>
            {
                Ok(fitted)
            }
            _ => Ok(plan),
        }
    }

    /// This plan (its depth known, its layout for one robot) on `chain`:
    /// the parameters, their noise model, the fleet's robots per set (as
    /// many as the ring's slots hold, dealt evenly) and the dry run over
    /// the whole horizon.
    fn on_chain<Sys: FlatSystem>(
        mut self,
        system: &Sys,
        ckks: CkksOptions,
        chain: Chain,
    ) -> Result<Plan, LoopError> {
        self.params = ckks.ring.params(self.depth, ckks.log_scale, chain)?;
        self.noise = noise_model(&self.params)?;
        self.layout = self.layout.with_robots(1);
        let capacity = (self.params.slots() / self.layout.robot_lanes()).max(1);
        let per = self.fleet.sets(capacity).first().map_or(1, |s| s.len());
        self.layout = self.layout.with_robots(per);
        self.prediction = predict(system, &self)?;
        Ok(self)
    }

    /// log₂ of the dry run's bound on every |value| the cloud returns, for
    /// a loop on a capacity chain (`None` for a rescaling loop, or a bound
    /// that is not finite).
    fn value_bits(&self) -> Option<f64> {
        let m = self.prediction.magnitude;
        (!self.prediction.rescales && m.is_finite() && m > 0.0).then(|| m.log2())
    }

    /// Bits between the top level's capacity (Q/2) and the largest
    /// value·scale of a reply the dry run bounds, for a capacity chain.
    fn margin_bits(&self) -> Option<f64> {
        let scale_bits = (self.depth + 1) as f64 * self.params.literal().log_scale as f64;
        let capacity = self.params.log_q_at(self.params.max_level()) - 1.0;
        self.value_bits().map(|v| capacity - scale_bits - v)
    }

    /// Number of samples over the horizon.
    pub fn steps(&self) -> usize {
        self.config.steps()
    }

    /// This plan over its planned horizon (itself, unless it is long or
    /// endless): what the dry run and the certificate go over.
    pub fn planned(&self) -> std::borrow::Cow<'_, Plan> {
        if self.config.is_long() {
            let mut p = self.clone();
            p.config.horizon = self.config.planned_horizon();
            std::borrow::Cow::Owned(p)
        } else {
            std::borrow::Cow::Borrowed(self)
        }
    }

    /// The fleet's robots per ciphertext set (one set of one robot unless
    /// a fleet).
    pub fn sets(&self) -> Vec<std::ops::Range<usize>> {
        self.fleet.sets(self.layout.robots())
    }

    /// The layout a domain of `lanes` lanes runs: one value per scalar for
    /// a single lane, else the plan's (whose lane count it must have).
    pub fn layout_for(&self, lanes: usize) -> Result<Layout, LoopError> {
        match lanes {
            1 => Ok(Layout::PerValue),
            n if n == self.layout.lanes() => Ok(self.layout),
            _ => Err(LoopError::Lanes {
                layout: self.layout,
                expected: self.layout.lanes(),
                got: lanes,
            }),
        }
    }

    /// The plant's CKKS domain for this plan: fresh keys (from OS entropy,
    /// or from `seed` — reproducible and INSECURE), told what the dry run
    /// predicts: the bound of every value the cloud returns (so replies
    /// travel at their lowest level), each reply's header and noise
    /// (checked and flooded on decryption), and the decryption policy.
    pub fn plant(&self, seed: Option<[u8; 32]>) -> Result<Encrypted, LoopError> {
        let mut plant = match seed {
            Some(seed) => {
                Encrypted::from_seed_insecure(&self.params, seed, self.layout.lanes(), &[])
            }
            None => Encrypted::generate(&self.params, self.layout.lanes(), &[]),
        }
        .map_err(LoopError::Keys)?;
        plant.compact_downlink(self.prediction.magnitude);
        plant.trim_replies(self.prediction.reply_trim);
        plant.set_decryption(self.config.decryption);
        plant.expect_replies(&self.prediction.replies);
        Ok(plant)
    }

    /// What the plant may tell the cloud at session setup.
    pub fn public(&self, system: &impl FlatSystem) -> PublicPlan {
        let info = system.info();
        let lit = self.params.literal();
        PublicPlan {
            system: self.system.to_string(),
            orders: info.orders.to_vec(),
            cloud_outputs: info.cloud_outputs.len(),
            period: self.config.period,
            integrator: self.config.integrator,
            log_n: lit.log_n,
            q: self.params.q().to_vec(),
            special: self.params.special_primes().to_vec(),
            log_scale: lit.log_scale,
            params_fingerprint: self.params.fingerprint(),
            depth: self.depth,
            layout: self.layout,
            clear_gains: (!self.config.encrypted_gains).then(|| self.step_gains.clone().into()),
            downlink_bits: None,
            reply_trim: self.prediction.reply_trim,
        }
    }
}

/// The features must not amplify an error of the estimate beyond this
/// (|∂feature/∂ẑᵢ|): above it, CKKS noise in ẑ decides the command.
pub const MAX_FEATURE_GAIN: f64 = 1e6;

/// The features at the estimates of the first samples of the clear loop
/// (where the measured initialization leaves derivatives at exactly 0)
/// must be well conditioned: an atan2(0, 0) or a division by an estimated
/// state that starts at 0 is refused before anything is encrypted, naming
/// the feature, the state and the estimate component.
fn check_conditioning<Sys: FlatSystem>(system: &Sys, plan: &Plan) -> Result<(), LoopError> {
    let info = system.info();
    let samples = info.orders.iter().copied().max().unwrap_or(0) + 1;
    // Robot 0: the structure of the first estimates is every robot's.
    let probe = Plan {
        config: LoopConfig {
            horizon: plan.config.period * samples as f64,
            ..plan.config.clone()
        },
        fleet: Fleet::default(),
        ..plan.clone()
    };
    let mut rec = Recording::new(
        info.states.iter().copied(),
        info.states.iter().copied(),
        info.inputs.iter().copied(),
    )?;
    let mut estimates = Vec::new();
    let hidden = Progress::new(0, "", true);
    let dim = info.chains()?.dim();
    let inspect = |reply: &[f64]| estimates.push(reply[..dim.min(reply.len())].to_vec());
    run(
        system,
        &probe,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &hidden,
        inspect,
    )?;
    let extension: Vec<usize> = info
        .extension
        .iter()
        .filter_map(|e| info.states.iter().position(|s| s == e))
        .collect();
    // ẑ of sample k is the reply of sample k − 1; sample 0 uses the exact
    // initial estimate the plant set itself.
    for (row, z_hat) in rec.mode_rows("clear").skip(1).zip(&estimates) {
        let held: Vec<f64> = extension.iter().map(|&i| row.state[i]).collect();
        crate::flat::check::conditioning(system, z_hat, &held, MAX_FEATURE_GAIN)?;
    }
    Ok(())
}

fn noise_model(params: &Params) -> Result<NoiseModel, LoopError> {
    worst_case_model(params)
}

/// The public part of a [`Plan`]: the system's structure, the CKKS
/// parameters, the depth and the slot layout — what a cloud may know. Gains
/// are included only when the plan declares them public (`encrypted_gains:
/// false`); encrypted gains and references travel as ciphertexts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PublicPlan {
    /// The system's name.
    pub system: String,
    /// Brunovsky chain orders.
    pub orders: Vec<usize>,
    /// Outputs of the cloud polynomial.
    pub cloud_outputs: usize,
    /// Sample period T (a plain constant of the cloud's circuit).
    pub period: f64,
    /// Observer integrator on the cloud.
    pub integrator: Integrator,
    /// log2 N.
    pub log_n: u32,
    /// Ciphertext primes q_0..q_L.
    pub q: Vec<u64>,
    /// Special primes P.
    pub special: Vec<u64>,
    /// log2 of the scale Δ.
    pub log_scale: u32,
    /// `Params::fingerprint` of those parameters.
    pub params_fingerprint: u64,
    /// Levels one sample consumes.
    pub depth: usize,
    /// Where the values sit (which lanes hold what).
    pub layout: Layout,
    /// The step gains, when they are public.
    pub clear_gains: Option<PublicGains>,
    /// The cloud drops what it returns to the lowest level holding values of
    /// this many bits (log2 of the dry run's largest |value| plus the
    /// encoder's headroom), when the plant asks for compact replies. It
    /// tells the cloud a bound on the size of the loop's values.
    pub downlink_bits: Option<f64>,
    /// The low bits of every coefficient the cloud drops from a
    /// relinearized reply (the trimmed wire form), when the plan trims.
    pub reply_trim: Option<crate::ckks::Trim>,
}

/// Step gains in a serializable form (per chain: K, T·K, T·L, Horner factors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PublicGains {
    /// One entry per chain: [K, T·K, T·L, (T/m)·L...].
    pub per_chain: Vec<Vec<Vec<f64>>>,
}

impl From<CloudGains<f64>> for PublicGains {
    fn from(g: CloudGains<f64>) -> Self {
        PublicGains {
            per_chain: g
                .per_chain
                .into_iter()
                .map(|s| {
                    let mut rows = vec![s.k, s.t_k, s.t_l];
                    rows.extend(s.horner_l);
                    rows
                })
                .collect(),
        }
    }
}

impl PublicPlan {
    /// A 64-bit fingerprint of everything in the public plan (FNV-1a over
    /// its canonical JSON): a message carries it, and a receiver that
    /// planned otherwise refuses it.
    pub fn fingerprint(&self) -> u64 {
        // Serializing plain numbers and strings cannot fail.
        let bytes = serde_json::to_vec(self).unwrap_or_default();
        bytes.iter().fold(0xcbf29ce484222325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x100000001b3)
        })
    }

    /// The CKKS parameters the plan names, rebuilt and checked (security
    /// and the fingerprint included).
    pub fn params(&self) -> Result<Params, LoopError> {
        let mut lit = ParamsLiteral::for_depth(self.log_n, 0, self.log_scale);
        lit.moduli = crate::ckks::ModuliSpec::Primes(self.q.clone());
        lit.special = crate::ckks::ModuliSpec::Primes(self.special.clone());
        let params = Params::new(lit)?;
        if params.fingerprint() != self.params_fingerprint {
            return Err(LoopError::PlanMismatch {
                what: "CKKS parameters fingerprint",
            });
        }
        Ok(params)
    }
}

/// The public plan is, by construction, what the cloud may know.
impl crate::ckks::public::sealed::Sealed for PublicPlan {}
impl crate::ckks::CloudHeld for PublicPlan {}
