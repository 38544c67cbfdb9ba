//! One closed-loop run in one mode, written once over a [`Domain`]: the
//! plant measures, computes its features and encodes; the cloud steps the
//! observer and feedback; the plant decodes, refreshes its estimate and
//! applies the input over the next sample.

use super::command::CommandGuard;
use super::config::{LoopConfig, ObserverInit, Pace};
use super::error::LoopError;
use super::exchange::{Answer, Exchange, Local};
use super::layout::{ExchangeError, Layout, LayoutGains, SampleIn};
use super::layout::{Lanes, SampleLanes};
use super::output::latency::Histogram;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::plan::Plan;
use super::plant::{Plant, PlantError};
use crate::control::Secret;
use crate::flat::{FlatSystem, Reference, ReferenceSample};
use crate::scalar::{Domain, DomainError, Scalar};
use std::ops::Range;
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
    /// Robots of a fleet that stopped (a singular input map, say), the
    /// others going on; a single robot's failure is the run's error.
    pub stopped: Vec<StoppedRobot>,
}

/// A fleet's robot that stopped, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct StoppedRobot {
    /// Its index in the fleet.
    pub robot: usize,
    /// The sample time it stopped at (the singularity's, when one).
    pub t: f64,
    /// The error that stopped it.
    pub reason: String,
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

/// Runs the loop in one domain (`mode` names it in records and errors) for
/// the plan's first set of robots (the only one unless a fleet).
/// Every completed sample is recorded even if a later one fails.
/// `inspect` sees every cloud answer (the `Bound` run reads its error bounds
/// there: the reply's values). A domain of one lane runs one value per
/// scalar (each robot its own values); one with the lanes of the plan's
/// layout runs that layout (a fleet set's robots side by side).
pub fn run<Sys: FlatSystem, D: Domain>(
    system: &Sys,
    plan: &Plan,
    domain: &mut D,
    mode: &str,
    rec: &mut Recording,
    progress: &Progress,
    inspect: impl FnMut(&[D::Value]),
) -> Result<RunStats, LoopError> {
    let set = plan.sets().into_iter().next().unwrap_or(0..1);
    run_set(system, plan, set, domain, mode, rec, progress, inspect)
}

/// [`run`] for the robots `set` of the plan's fleet (one ciphertext set).
#[allow(clippy::too_many_arguments)]
pub fn run_set<Sys: FlatSystem, D: Domain>(
    system: &Sys,
    plan: &Plan,
    set: Range<usize>,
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
        set,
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
        set: plan.sets().into_iter().next().unwrap_or(0..1),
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
    /// The fleet's robots this run carries.
    set: Range<usize>,
    mode: &'a str,
    rec: &'a mut Recording,
    progress: &'a Progress,
}

/// One robot of a run: its plant, reference, estimate and command guard.
struct Robot<'a, Sys> {
    index: usize,
    plant: Plant<'a, Sys>,
    reference: Reference,
    z_hat: Vec<f64>,
    guard: CommandGuard,
    previous_extension: Option<Vec<f64>>,
    /// The last measurements, newest last (as many as the longest chain):
    /// what the observer restarts from after a new session.
    recent: std::collections::VecDeque<Vec<f64>>,
    stopped: bool,
}

/// The estimate a restarted observer starts from: each flat output and its
/// derivatives from backward differences of the last measurements (zero
/// for the derivatives the history is too short for). After an outage the
/// robot is moving, and a zero velocity estimate would give the input map
/// a wrong heading.
fn estimate_from_measurements(
    recent: &std::collections::VecDeque<Vec<f64>>,
    orders: &[usize],
    period: f64,
) -> Vec<f64> {
    let mut z = Vec::new();
    for (i, &g) in orders.iter().enumerate() {
        // Newest first: d[0] = y_k, then differences of increasing order.
        let mut d: Vec<f64> = recent.iter().rev().map(|y| y[i]).collect();
        for j in 0..g {
            z.push(d.first().map_or(0.0, |&v| v / period.powi(j as i32)));
            d = d.windows(2).map(|w| w[0] - w[1]).collect();
        }
    }
    z
}

/// What a robot measured and sent this sample.
struct Sent {
    y: Vec<f64>,
    z_ref: Vec<f64>,
    v_ref: Vec<f64>,
    reference: Lanes,
    sample: Option<SampleLanes>,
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
        let fleet = &self.plan.fleet;
        // A fleet's robot stops on its own error; a single robot's is the run's.
        let alone = fleet.robots <= 1;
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
        let mut robots = Vec::with_capacity(self.set.len());
        for index in self.set.clone() {
            let plant = Plant::new(system, fleet.initial_state(system, cfg, index)?);
            let y0 = plant.measure().map_err(|e| flat(0.0, e))?;
            let z_hat = match &cfg.initial_estimate {
                Some(z) if index == 0 => {
                    crate::flat::check_len(info.name, "initial estimate", chains.dim(), z.len())?;
                    z.clone()
                }
                _ => initial_estimate(&y0, chains.orders(), cfg.observer_init),
            };
            robots.push(Robot {
                index,
                plant,
                reference: fleet.reference(&cfg.reference, index),
                z_hat,
                guard: CommandGuard::new(system.input_limits(), info.inputs.len()),
                previous_extension: None,
                recent: std::collections::VecDeque::new(),
                stopped: false,
            });
        }
        let mut stats = RunStats::default();
        // Robots side by side in one exchange, or one exchange each (a
        // one-lane domain).
        let joined = layout.robots() > 1;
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
                let tick = clock + period.saturating_mul(u32::try_from(k).unwrap_or(u32::MAX));
                if let Some(wait) = tick.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
                tick + period
            });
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
            let mut stop = |robot: &mut Robot<Sys>, e: LoopError| -> Result<(), LoopError> {
                if alone {
                    return Err(e);
                }
                robot.stopped = true;
                stats.stopped.push(StoppedRobot {
                    robot: robot.index,
                    t: match &e {
                        LoopError::Singular { t, .. } => *t,
                        _ => t,
                    },
                    reason: e.to_string(),
                });
                Ok(())
            };
            // Plant, off the clock: measure, sample the reference, watch
            // the extension state.
            let mut sent: Vec<Option<Sent>> = Vec::with_capacity(robots.len());
            for robot in robots.iter_mut() {
                if robot.stopped {
                    sent.push(None);
                    continue;
                }
                let measured = (|| {
                    let y = robot.plant.measure().map_err(|e| flat(t, e))?;
                    let ReferenceSample { z_ref, v_ref } =
                        robot.reference.sample(t, &chains).map_err(|e| flat(t, e))?;
                    check_extension(
                        system,
                        mode,
                        t,
                        cfg.period,
                        robot.plant.state(),
                        &extension[..extension.len().min(1)],
                        &mut robot.previous_extension,
                    )?;
                    Ok::<_, LoopError>((y, z_ref, v_ref))
                })();
                match measured {
                    Ok((y, z_ref, v_ref)) => sent.push(Some({
                        if robot.recent.len() == chains.orders().iter().copied().max().unwrap_or(1)
                        {
                            robot.recent.pop_front();
                        }
                        robot.recent.push_back(y.clone());
                        Sent {
                            reference: layout.reference_lanes(&z_ref, &v_ref),
                            y,
                            z_ref,
                            v_ref,
                            sample: None,
                        }
                    })),
                    Err(e) => {
                        stop(robot, e)?;
                        sent.push(None);
                    }
                }
            }
            if sent.iter().all(Option::is_none) {
                break;
            }
            let before = exchange.traffic();
            // The reference is known in advance: it is encrypted off the
            // critical path (its bytes still count).
            let single = !joined && robots.len() == 1;
            if joined || single {
                let refs: Vec<Option<&Lanes>> = sent
                    .iter()
                    .map(|s| s.as_ref().map(|s| &s.reference))
                    .collect();
                if let Some(lanes) = layout.join(&refs) {
                    exchange.reference(&lanes).map_err(to_loop)?;
                }
            }
            let referenced = exchange.traffic();
            if exchange.restarted() {
                // A new session knows nothing of the past: the observer
                // starts over from what the plant measures.
                for (robot, s) in robots.iter_mut().zip(&sent) {
                    if s.is_some() {
                        robot.z_hat =
                            estimate_from_measurements(&robot.recent, chains.orders(), cfg.period);
                    }
                }
                stats.observer_restarts += 1;
            }

            let started = Instant::now();
            // Plant: features from the estimate, with the extension states
            // (controller integrators) known exactly.
            for (robot, s) in robots.iter_mut().zip(sent.iter_mut()) {
                let Some(s) = s else { continue };
                let lanes = (|| {
                    let mut x_hat = system
                        .state_unchecked(&robot.z_hat)
                        .map_err(|e| flat(t, e))?;
                    for &i in &extension {
                        x_hat[i] = robot.plant.state()[i];
                    }
                    let features = system.state_features(&x_hat).map_err(|e| flat(t, e))?;
                    check_features(system, mode, t, cfg.feature_limit, &features)?;
                    let sample = SampleIn {
                        z_hat: &robot.z_hat,
                        y: &s.y,
                        features: &features,
                        z_ref: &s.z_ref,
                        v_ref: &s.v_ref,
                    };
                    layout.sample_lanes(system, &sample).map_err(to_loop)
                })();
                match lanes {
                    Ok(l) => s.sample = Some(l),
                    Err(e) => stop(robot, e)?,
                }
            }
            let mut replies: Vec<Option<Lanes>> = vec![None; robots.len()];
            // No usable reply (none in time, or late): the sample did not
            // happen as far as the plant is concerned — a late reply is
            // dropped whole, estimate included, since its estimate assumes
            // its command was applied.
            let mut missed = false;
            let mut ask =
                |exchange: &mut dyn FnMut(Option<Duration>) -> Result<Answer, LoopError>| {
                    let within = deadline.map(|d| d.saturating_duration_since(Instant::now()));
                    // A sample already past its deadline (after a stall: a new
                    // session's setup, say) is not sent at all.
                    let answer = match within {
                        Some(w) if w.is_zero() => Answer::Missed,
                        _ => exchange(within)?,
                    };
                    match answer {
                        Answer::Reply(r) if deadline.is_none_or(|d| Instant::now() <= d) => {
                            Ok(Some(r))
                        }
                        _ => {
                            missed = true;
                            Ok::<_, LoopError>(None)
                        }
                    }
                };
            if joined {
                let values: Vec<Option<&Lanes>> = sent
                    .iter()
                    .map(|s| {
                        s.as_ref()
                            .and_then(|s| s.sample.as_ref())
                            .map(|l| &l.values)
                    })
                    .collect();
                if let Some(values) = layout.join(&values) {
                    let lanes = SampleLanes {
                        values,
                        offset: Vec::new(),
                        rows: Vec::new(),
                    };
                    let reply = ask(&mut |w| exchange.sample(&lanes, w).map_err(to_loop))?;
                    if let Some(reply) = reply {
                        for (r, lanes) in layout.split(&reply, robots.len()).into_iter().enumerate()
                        {
                            replies[r] = Some(lanes);
                        }
                    }
                }
            } else {
                for (r, s) in sent.iter().enumerate() {
                    let Some(Sent {
                        sample: Some(lanes),
                        reference,
                        ..
                    }) = s
                    else {
                        continue;
                    };
                    if !single {
                        exchange.reference(reference).map_err(to_loop)?;
                    }
                    replies[r] = ask(&mut |w| exchange.sample(lanes, w).map_err(to_loop))?;
                }
            }
            let mut inputs: Vec<Option<(Vec<f64>, Vec<f64>)>> = vec![None; robots.len()];
            for (r, robot) in robots.iter_mut().enumerate() {
                if replies[r].is_none() && sent[r].as_ref().is_some_and(|s| s.sample.is_some()) {
                    // Sent, not answered in time: the fallback input, the
                    // estimate kept.
                    inputs[r] = Some((robot.z_hat.clone(), system.safe_input(robot.guard.held())));
                    continue;
                }
                let (
                    Some(reply),
                    Some(Sent {
                        sample: Some(lanes),
                        ..
                    }),
                ) = (&replies[r], &sent[r])
                else {
                    continue;
                };
                let read = (|| {
                    let (next, cloud_out) = layout.read(reply, lanes).map_err(to_loop)?;
                    let u = robot
                        .guard
                        .admit(system.plant_input(&cloud_out).map_err(|e| flat(t, e))?);
                    Ok::<_, LoopError>((next, u))
                })();
                match read {
                    Ok(v) => inputs[r] = Some(v),
                    Err(e) => stop(robot, e)?,
                }
            }
            if missed {
                stats.fallback_samples += 1;
                stats.deadline_misses += u64::from(realtime);
            } else {
                stats.latencies.record(started.elapsed());
            }
            (stats.commands_clipped, stats.commands_rejected) =
                robots.iter().fold((0, 0), |(c, j), r| {
                    (c + r.guard.clipped, j + r.guard.rejected)
                });
            let after = exchange.traffic();
            stats.bytes = SampleBytes {
                reference: referenced.up - before.up,
                sample: after.up - referenced.up,
                reply: after.down - before.down,
            };

            for ((robot, s), input) in robots.iter_mut().zip(&sent).zip(inputs) {
                let (Some(s), Some((next, u))) = (s, input) else {
                    continue;
                };
                let advanced = (|| {
                    let x_ref = system.state(&s.z_ref).map_err(|e| flat(t, e))?;
                    self.rec
                        .push_robot(mode, robot.index, t, robot.plant.state(), &x_ref, &u)?;
                    robot
                        .plant
                        .advance(&u, t, t_at(k + 1))
                        .map_err(|e| match e {
                            PlantError::Flat(f) => flat(t, f),
                            PlantError::Ode(o) => LoopError::Ode {
                                mode: mode.into(),
                                t,
                                source: o,
                            },
                        })
                })();
                match advanced {
                    Ok(()) => robot.z_hat = next,
                    Err(e @ LoopError::Record(_)) => return Err(e),
                    Err(e) => stop(robot, e)?,
                }
            }
            stats.steps = k + 1;
            self.progress.step();
        }
        if !alone && robots.iter().all(|r| r.stopped) && !robots.is_empty() {
            return Err(LoopError::FleetStopped {
                mode: mode.into(),
                robots: robots.len(),
            });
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

#[cfg(test)]
mod tests {
    use super::estimate_from_measurements;

    #[test]
    fn a_restarted_estimate_differences_the_last_measurements() {
        // y = (t², 3t) sampled at t = 0.1, 0.2, 0.3 (period 0.1).
        let recent = [0.1f64, 0.2, 0.3]
            .iter()
            .map(|&t| vec![t * t, 3.0 * t])
            .collect();
        let z = estimate_from_measurements(&recent, &[3, 2], 0.1);
        let want = [0.09, 0.5, 2.0, 0.9, 3.0];
        for (a, b) in z.iter().zip(want) {
            assert!((a - b).abs() < 1e-9, "{z:?}");
        }
        // Too short a history: the derivatives it cannot give are zero.
        let one = [vec![1.0, 2.0]].into_iter().collect();
        assert_eq!(
            estimate_from_measurements(&one, &[2, 2], 0.1),
            [1.0, 0.0, 2.0, 0.0]
        );
    }
}
