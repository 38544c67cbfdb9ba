//! One closed-loop run in one mode, written once over a [`Domain`]: the
//! plant measures, computes its features and encodes; the cloud steps the
//! observer and feedback; the plant decodes, refreshes its estimate and
//! applies the input over the next sample.

use super::command::CommandGuard;
use super::config::{LoopConfig, ObserverInit, Pace};
use super::error::LoopError;
use super::exchange::{Answer, Exchange, Local};
use super::layout::{ExchangeError, Layout, LayoutGains, SampleIn};
use super::output::latency::Histogram;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::plan::Plan;
use super::plant::{Plant, PlantError};
use crate::control::Secret;
use crate::flat::{FlatSystem, ReferenceSample};
use crate::scalar::{Domain, DomainError, Scalar};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What a run measured besides the recorded trajectory.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    /// Samples completed.
    pub steps: usize,
    /// Plant encode + cloud + plant decode, per answered sample.
    pub latencies: Histogram,
    /// Payload bytes of a sample (the last one), per kind of value; the
    /// gains and keys, sent once at setup, not.
    pub bytes: SampleBytes,
    /// Commands saturated to the system's input limits.
    pub commands_clipped: u64,
    /// Commands not applied (not finite); the held last input was.
    pub commands_rejected: u64,
    /// Samples run on the fallback input: no reply in time, or no session.
    pub fallback_samples: u64,
    /// Samples without a usable reply by their deadline, the end of their
    /// period (real-time pace only): a late reply is dropped whole.
    pub deadline_misses: u64,
    /// Times the observer restarted from the measurements (a new session
    /// after the cloud lost the old one).
    pub observer_restarts: u64,
}

/// Payload bytes of one sample, per kind of value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SampleBytes {
    /// Plant → cloud: the reference values encoded ahead of the sample
    /// (0 when the layout carries the reference in the sample's value).
    pub reference: usize,
    /// Plant → cloud: the sample's own values.
    pub sample: usize,
    /// Cloud → plant: the reply.
    pub reply: usize,
}

impl SampleBytes {
    /// Plant → cloud in all.
    pub fn up(&self) -> usize {
        self.reference + self.sample
    }
    /// Cloud → plant in all.
    pub fn down(&self) -> usize {
        self.reply
    }
}

/// Set by [`request_stop`]: running loops end after their current sample.
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks every running loop of the process to end after its current sample
/// (a SIGINT/SIGTERM handler's job): what ran is recorded and reported as
/// for a run that reached its horizon. Loops started later end at once.
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether [`request_stop`] was called.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// The initial plant state: the configured one, else the system's own
/// (`FlatSystem::default_initial_state`), else the reference at t = 0 moved
/// by 0.5 in every flat output.
pub fn initial_state<Sys: FlatSystem>(
    system: &Sys,
    cfg: &LoopConfig,
) -> Result<Vec<f64>, LoopError> {
    let info = system.info();
    if let Some(x) = cfg
        .initial_state
        .clone()
        .or_else(|| system.default_initial_state())
    {
        crate::flat::check_len(info.name, "initial state", info.states.len(), x.len())?;
        return Ok(x);
    }
    let chains = info.chains()?;
    let mut z = cfg.reference.sample(0.0, &chains)?.z_ref;
    for i in 0..chains.count() {
        z[chains.range(i).start] += 0.5;
    }
    Ok(system.state(&z)?)
}

/// The first estimate ẑ(0).
fn initial_estimate(y: &[f64], orders: &[usize], init: ObserverInit) -> Vec<f64> {
    let mut z = Vec::new();
    for (yi, &g) in y.iter().zip(orders) {
        z.push(match init {
            ObserverInit::Measured => *yi,
            ObserverInit::Zero => 0.0,
        });
        z.extend(std::iter::repeat_n(0.0, g - 1));
    }
    z
}

/// Runs the loop in one domain (`mode` names it in records and errors).
/// Every completed sample is recorded even if a later one fails.
/// `inspect` sees every cloud answer (the `Bound` run reads its error bounds
/// there: the reply's values). A domain of one lane runs one value per
/// scalar; one with the lanes of the plan's layout runs that layout.
pub fn run<Sys: FlatSystem, D: Domain>(
    system: &Sys,
    plan: &Plan,
    domain: &mut D,
    mode: &str,
    rec: &mut Recording,
    progress: &Progress,
    inspect: impl FnMut(&[D::Value]),
) -> Result<RunStats, LoopError> {
    let layout = plan.layout_for(domain.lanes())?;
    let mut looped = Looped {
        system,
        plan,
        layout,
        mode,
        rec,
        progress,
    };
    if plan.config.encrypted_gains {
        // Encoded once, at setup (off the per-sample clock).
        let lanes = layout.gain_lanes(&plan.step_gains)?;
        let gains = encode_gains(domain, &lanes).map_err(|source| LoopError::Domain {
            mode: mode.into(),
            t: 0.0,
            source,
        })?;
        let mut local =
            Local::new(system, layout, domain, gains, inspect).renewing(lanes, encode_gains::<D>);
        looped.run(&mut local)
    } else {
        let gains = layout.clear_gains(&plan.step_gains)?;
        looped.run(&mut Local::new(system, layout, domain, gains, inspect))
    }
}

/// Runs the loop with the cloud behind `exchange` (a network session, say)
/// in the plan's layout; the plan and the records are as in [`run`].
pub fn run_over<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    exchange: &mut impl Exchange,
    mode: &str,
    rec: &mut Recording,
    progress: &Progress,
) -> Result<RunStats, LoopError> {
    let layout = plan.layout;
    Looped {
        system,
        plan,
        layout,
        mode,
        rec,
        progress,
    }
    .run(exchange)
}

/// Gains of the domain's values; the first encoding failure is the error.
fn encode_gains<D: Domain>(
    domain: &mut D,
    lanes: &LayoutGains<Vec<f64>>,
) -> Result<LayoutGains<Secret<D::Value>>, DomainError> {
    let mut failed = None;
    let gains = lanes.map(|l| {
        Secret(domain.encode(l).unwrap_or_else(|e| {
            let fault = crate::scalar::Fault::new("encode gain", e.to_string());
            failed.get_or_insert(e);
            D::Value::from_fault(fault)
        }))
    });
    match failed {
        Some(e) => Err(e),
        None => Ok(gains),
    }
}

/// One run's fixed context.
struct Looped<'a, Sys> {
    system: &'a Sys,
    plan: &'a Plan,
    layout: Layout,
    mode: &'a str,
    rec: &'a mut Recording,
    progress: &'a Progress,
}

impl<Sys: FlatSystem> Looped<'_, Sys> {
    /// The loop over `exchange`, which carries each sample to the cloud.
    pub fn run(&mut self, exchange: &mut impl Exchange) -> Result<RunStats, LoopError> {
        let (system, cfg, layout, mode) = (self.system, &self.plan.config, self.layout, self.mode);
        let info = system.info();
        let chains = info.chains()?;
        let extension: Vec<usize> = info
            .extension
            .iter()
            .filter_map(|e| info.states.iter().position(|s| s == e))
            .collect();
        let mut plant = Plant::new(system, initial_state(system, cfg)?);
        let t_at = |k: usize| k as f64 * cfg.period;
        let flat = |t: f64, source| LoopError::Flat {
            mode: mode.into(),
            t,
            source,
        };
        let dom = |t: f64, source| LoopError::Domain {
            mode: mode.into(),
            t,
            source,
        };
        let y0 = plant.measure().map_err(|e| flat(0.0, e))?;
        let mut z_hat = match &cfg.initial_estimate {
            Some(z) => {
                crate::flat::check_len(info.name, "initial estimate", chains.dim(), z.len())?;
                z.clone()
            }
            None => initial_estimate(&y0, chains.orders(), cfg.observer_init),
        };
        let mut stats = RunStats::default();
        let mut guard = CommandGuard::new(system.input_limits(), info.inputs.len());
        let mut previous_extension: Option<Vec<f64>> = None;
        let clock = Instant::now();
        let realtime = cfg.pace == Pace::Realtime;
        let period = Duration::try_from_secs_f64(cfg.period).unwrap_or(Duration::MAX);

        for k in 0..cfg.steps() {
            if stop_requested() {
                break;
            }
            let t = t_at(k);
            // Real time: the sample starts at its tick; its reply is due at
            // the next one.
            let deadline = realtime.then(|| {
                let tick = clock + period.saturating_mul(k as u32);
                if let Some(wait) = tick.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                tick + period
            });
            let y = plant.measure().map_err(|e| flat(t, e))?;
            let ReferenceSample { z_ref, v_ref } =
                cfg.reference.sample(t, &chains).map_err(|e| flat(t, e))?;
            check_extension(
                system,
                mode,
                t,
                cfg.period,
                plant.state(),
                &extension[..extension.len().min(1)],
                &mut previous_extension,
            )?;

            let to_loop = |e| match e {
                ExchangeError::Domain(d) => dom(t, d),
                ExchangeError::Control(c) => LoopError::Control(c),
                ExchangeError::Flat(f) => flat(t, f),
                ExchangeError::Session(source) => LoopError::Session {
                    mode: mode.into(),
                    t,
                    source,
                },
            };
            let before = exchange.traffic();
            // The reference is known in advance: it is encrypted off the
            // critical path (its bytes still count).
            let reference = layout.reference_lanes(&z_ref, &v_ref);
            exchange.reference(&reference).map_err(to_loop)?;
            let referenced = exchange.traffic();
            if exchange.restarted() {
                // A new session knows nothing of the past: the observer
                // starts over from what the plant measures, as at t = 0.
                z_hat = initial_estimate(&y, chains.orders(), cfg.observer_init);
                stats.observer_restarts += 1;
            }

            let started = Instant::now();
            // Plant: features from the estimate, with the extension states
            // (controller integrators) known exactly.
            let mut x_hat = system.state_unchecked(&z_hat).map_err(|e| flat(t, e))?;
            for &i in &extension {
                x_hat[i] = plant.state()[i];
            }
            let features = system.state_features(&x_hat).map_err(|e| flat(t, e))?;
            check_features(system, mode, t, cfg.feature_limit, &features)?;
            let sample = SampleIn {
                z_hat: &z_hat,
                y: &y,
                features: &features,
                z_ref: &z_ref,
                v_ref: &v_ref,
            };
            let lanes = layout.sample_lanes(system, &sample).map_err(to_loop)?;
            let within = deadline.map(|d| d.saturating_duration_since(Instant::now()));
            // A sample already past its deadline (after a stall: a new
            // session's setup, say) is not sent at all.
            let answer = match within {
                Some(w) if w.is_zero() => Answer::Missed,
                _ => exchange.sample(&lanes, within).map_err(to_loop)?,
            };
            let on_time = deadline.is_none_or(|d| Instant::now() <= d);
            let (next, u) = match answer {
                Answer::Reply(reply) if on_time => {
                    let (next, cloud_out) = layout.read(&reply, lanes.offset).map_err(to_loop)?;
                    let u = guard.admit(system.plant_input(&cloud_out).map_err(|e| flat(t, e))?);
                    stats.latencies.record(started.elapsed());
                    (next, u)
                }
                // No usable reply: the sample did not happen on the cloud's
                // side as far as the plant is concerned (a late reply is
                // dropped whole, estimate included, since its estimate
                // assumes its command was applied).
                _ => {
                    stats.deadline_misses += u64::from(realtime);
                    stats.fallback_samples += 1;
                    (z_hat.clone(), system.safe_input(guard.held()))
                }
            };
            (stats.commands_clipped, stats.commands_rejected) = (guard.clipped, guard.rejected);
            let after = exchange.traffic();
            stats.bytes = SampleBytes {
                reference: referenced.up - before.up,
                sample: after.up - referenced.up,
                reply: after.down - before.down,
            };

            let x_ref = system.state(&z_ref).map_err(|e| flat(t, e))?;
            self.rec.push(mode, t, plant.state(), &x_ref, &u)?;
            plant.advance(&u, t, t_at(k + 1)).map_err(|e| match e {
                PlantError::Flat(f) => flat(t, f),
                PlantError::Ode(o) => LoopError::Ode {
                    mode: mode.into(),
                    t,
                    source: o,
                },
            })?;
            z_hat = next;
            stats.steps = k + 1;
            self.progress.step();
        }
        Ok(stats)
    }
}

/// The system's own words for its singularity (its guard evaluated where
/// every derivative vanishes), or a generic description.
fn singularity_reason<Sys: FlatSystem>(system: &Sys, what: &str) -> String {
    let dim = system.info().chains().map(|c| c.dim()).unwrap_or(0);
    match system.singularity(&vec![0.0; dim]) {
        Err(crate::flat::FlatError::Singular { reason, .. }) => reason.to_string(),
        _ => format!("{what} = 0"),
    }
}

/// The first dynamic-extension state (the unicycle's and the car's v, the
/// PVTOL's thrust ξ) is the denominator of Ψ: reaching or crossing zero
/// between two samples is the singularity of eq. (30), reported at the
/// interpolated time. (The guard on Φ alone would only see exact zeros at
/// the sampling instants.)
fn check_extension<Sys: FlatSystem>(
    system: &Sys,
    mode: &str,
    t: f64,
    period: f64,
    x: &[f64],
    extension: &[usize],
    previous: &mut Option<Vec<f64>>,
) -> Result<(), LoopError> {
    let now: Vec<f64> = extension.iter().map(|&i| x[i]).collect();
    if let Some(before) = previous.as_ref() {
        for (j, (&b, &a)) in before.iter().zip(&now).enumerate() {
            if b.signum() != a.signum() || a.abs() < 1e-9 {
                let name = system.info().states[extension[j]];
                let hit =
                    t - period + period * b.abs() / (b.abs() + a.abs()).max(f64::MIN_POSITIVE);
                return Err(LoopError::Singular {
                    mode: mode.into(),
                    t: hit,
                    feature: name,
                    value: 0.0,
                    reason: format!(
                        "{name} crossed 0 between samples; {}",
                        singularity_reason(system, name)
                    ),
                });
            }
        }
    }
    *previous = Some(now);
    Ok(())
}

fn check_features<Sys: FlatSystem>(
    system: &Sys,
    mode: &str,
    t: f64,
    limit: f64,
    features: &[f64],
) -> Result<(), LoopError> {
    let info = system.info();
    // NaN counts as out of bounds.
    match features.iter().position(|f| f.is_nan() || f.abs() > limit) {
        Some(i) => Err(LoopError::Singular {
            mode: mode.into(),
            t,
            feature: info.features.get(i).copied().unwrap_or("?"),
            value: features[i],
            reason: singularity_reason(system, "a denominator"),
        }),
        None => Ok(()),
    }
}
