//! `flatcrypt simulate`: the loop in every requested mode, side by side,
//! with the trajectory, Figure 2 and a report written to one directory.

use super::error::LoopError;
use super::fleet::par_map;
use super::output::latency::LatencyMs;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::output::report::{
    BytesPerStep, DeviationCheck, ErrorBound, ParamsReport, Report, max_abs_state_diff,
};
use super::output::report::{CommandReport, NetworkReport};
use super::output::report::{
    FleetReport, Spread, StoppedReport, fleet_deviation, fleet_state_diff,
};
use super::plan::{Plan, PlanOptions};
use super::run::{RunStats, SampleBytes, run_over, run_set};
use super::session::{CloudLink, Remote};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use crate::scalar::{Clear, DecryptionReport, Domain, Quantized};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Which runs `simulate` performs (the `Bound` dry run always runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Mode {
    /// f64 only.
    Clear,
    /// f64 and fixed point.
    Quantized,
    /// f64 and CKKS.
    Encrypted,
    /// All of them.
    #[default]
    All,
}

impl Mode {
    fn quantized(self) -> bool {
        matches!(self, Mode::Quantized | Mode::All)
    }
    fn encrypted(self) -> bool {
        matches!(self, Mode::Encrypted | Mode::All)
    }
}

/// Everything `simulate` needs besides the system.
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    /// Runs to perform.
    pub mode: Mode,
    /// The loop to plan.
    pub plan: PlanOptions,
    /// Output directory.
    pub out: PathBuf,
    /// No progress bar.
    pub quiet: bool,
    /// Deterministic keys and noise (reproducible runs; INSECURE).
    pub seed: Option<[u8; 32]>,
}

impl SimulateOptions {
    /// The paper's experiment in every mode, written to `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        SimulateOptions {
            mode: Mode::default(),
            plan: PlanOptions::default(),
            out: out.into(),
            quiet: false,
            seed: None,
        }
    }
}

/// What `simulate` wrote and measured.
#[derive(Debug)]
pub struct Simulation {
    /// The plan every mode ran.
    pub plan: Plan,
    /// The report (also in `report.json`).
    pub report: Report,
    /// The recorded trajectories of every mode.
    pub recording: Recording,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// [`simulate`] for a built-in system, by name (`flatcrypt systems`).
pub fn simulate_builtin(name: &str, opts: &SimulateOptions) -> Result<Simulation, LoopError> {
    struct Visitor<'a>(&'a SimulateOptions);
    impl SystemVisitor for Visitor<'_> {
        type Output = Result<Simulation, LoopError>;
        fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(
            self,
            system: &Sys,
        ) -> Self::Output {
            simulate(system, self.0)
        }
    }
    visit(name, Visitor(opts))?
}

/// Plans `system`'s loop once, runs it in every requested mode, and writes
/// `trajectory.csv`, `report.json` (with the certificate) and the figures
/// to `opts.out` — what was recorded is written even when a run fails.
pub fn simulate<Sys: FlatSystem + Sync>(
    system: &Sys,
    opts: &SimulateOptions,
) -> Result<Simulation, LoopError> {
    let plan = Plan::new(system, &opts.plan)?;
    write_runs(system, plan, opts, |plan, rec| {
        run_modes(system, plan, opts, rec)
    })
}

/// The plant program: `plan`'s loop with the cloud at the other end of
/// `link`, the physical plant simulated here, written as `simulate` writes
/// (its rows with mode `encrypted`), with the link's numbers in the report.
pub fn run_plant<Sys: FlatSystem, L: CloudLink>(
    system: &Sys,
    opts: &SimulateOptions,
    link: L,
    log: fn(&str),
) -> Result<Simulation, LoopError> {
    let plan = Plan::new(system, &opts.plan)?;
    // One session carries one set of ciphertexts.
    if plan.sets().len() > 1 {
        return Err(LoopError::FleetOverNetwork {
            robots: plan.fleet.robots,
            sets: plan.sets().len(),
        });
    }
    write_runs(system, plan, opts, |plan, rec| {
        let mut plant = plan.plant(opts.seed)?;
        let session = |e| LoopError::Session {
            mode: "encrypted".into(),
            t: 0.0,
            source: Box::new(e),
        };
        let started = std::time::Instant::now();
        let mut remote = Remote::open(system, plan, &mut plant, link, log).map_err(session)?;
        let setup_ms = started.elapsed().as_secs_f64() * 1e3;
        let progress = Progress::new(plan.steps() as u64, "encrypted", opts.quiet);
        let stats = run_over(system, plan, &mut remote, "encrypted", rec, &progress);
        progress.finish();
        let rtt_ms = LatencyMs::from_histogram(&remote.round_trips);
        let (setup_bytes, reconnects) = (remote.setup_bytes as u64, remote.counters.reconnects);
        // A plant that leaves says so, so the cloud frees its session now.
        let closed = remote.close();
        let stats = stats?;
        if let Err(e) = closed {
            log(&format!("closing the session: {e}"));
        }
        let decryption = Some(plant.decryption_report());
        let mut report = report(system, plan, rec, Some(&stats), decryption, stats.steps)?;
        if plan.fleet.robots > 1 {
            let stopped = stopped_reports("encrypted", &stats);
            fleet_report(system, plan, rec, &mut report, stopped)?;
        }
        report.network = Some(NetworkReport {
            rtt_ms,
            setup_bytes,
            setup_ms,
            deadline_misses: stats.deadline_misses,
            fallback_samples: stats.fallback_samples,
            reconnects,
            observer_restarts: stats.observer_restarts,
        });
        Ok(report)
    })
}

/// Rows per mode a long or endless run keeps in memory (thinned evenly
/// over the run) for its figures and report; every row is in
/// `trajectory.csv`.
pub const ENDLESS_ROWS_KEPT: usize = 20_000;

/// Creates the output directory, records what `runs` runs (streaming the
/// CSV as it goes; what was recorded stays even when a run fails), and
/// writes the figures and `report.json`.
fn write_runs<Sys: FlatSystem>(
    system: &Sys,
    plan: Plan,
    opts: &SimulateOptions,
    runs: impl FnOnce(&Plan, &mut Recording) -> Result<Report, LoopError>,
) -> Result<Simulation, LoopError> {
    let info = system.info();
    std::fs::create_dir_all(&opts.out).map_err(|e| LoopError::Io {
        path: opts.out.display().to_string(),
        source: e,
    })?;
    let refs: Vec<String> = info.states.iter().map(|s| format!("{s}_ref")).collect();
    let mut rec = Recording::new(
        info.states.iter().copied(),
        refs,
        info.inputs.iter().copied(),
    )?;
    if plan.fleet.robots > 1 {
        rec = rec.for_fleet(plan.fleet.record.clone());
    }
    let csv = opts.out.join("trajectory.csv");
    // Rows go to the file as they come; a long or endless run keeps a
    // thinned subset in memory for the figures and the report.
    let keep = if plan.config.is_long() {
        ENDLESS_ROWS_KEPT
    } else {
        usize::MAX
    };
    rec = rec.streaming(&csv, keep)?;
    let outcome = runs(&plan, &mut rec);
    let report = rec.write_csv_then(&csv, outcome)?;
    let mut files = vec![csv];
    #[cfg(feature = "plots")]
    files.extend(super::output::figures::write(
        system, &rec, &report, &opts.out,
    )?);
    let json = opts.out.join("report.json");
    report.write_json(&json)?;
    files.push(json);
    Ok(Simulation {
        plan,
        report,
        recording: rec,
        files,
    })
}

/// The robots of a fleet that stopped in `mode`'s run, for the report.
fn stopped_reports(mode: &str, stats: &RunStats) -> Vec<StoppedReport> {
    stats
        .stopped
        .iter()
        .map(|r| StoppedReport {
            mode: mode.into(),
            robot: r.robot,
            t: r.t,
            reason: r.reason.clone(),
        })
        .collect()
}

fn run_modes<Sys: FlatSystem + Sync>(
    system: &Sys,
    plan: &Plan,
    opts: &SimulateOptions,
    rec: &mut Recording,
) -> Result<Report, LoopError> {
    let sets = plan.sets().len() as u64;
    let bar = |label: &str| {
        Progress::new(
            (plan.steps() as u64).saturating_mul(sets),
            label,
            opts.quiet,
        )
    };
    // An endless run is one mode: nothing would follow it.
    let endless = plan.config.is_endless();
    if endless && matches!(opts.mode, Mode::All | Mode::Quantized) {
        return Err(LoopError::EndlessModes);
    }
    let mut stopped = Vec::new();
    let mut note = |mode: &str, s: &RunStats| stopped.extend(stopped_reports(mode, s));
    let mut steps = 0;
    if !endless || opts.mode == Mode::Clear {
        let p = bar("clear");
        let (s, _) = run_sets(
            system,
            plan,
            rec,
            &p,
            "clear",
            |_| Ok(Clear::default()),
            |_| None,
        )?;
        note("clear", &s);
        steps = s.steps;
        p.finish();
    }

    let mut stats = None;
    let mut decryption = None;
    if opts.mode.quantized() {
        let p = bar("quantized");
        let quantized = |_| Ok(Quantized::new(plan.config.frac_bits));
        let (s, _) = run_sets(system, plan, rec, &p, "quantized", quantized, |_| None)?;
        note("quantized", &s);
        p.finish();
    }
    if opts.mode.encrypted() {
        let p = bar("encrypted");
        // Each set its own keys (from OS entropy, or the seed moved by the
        // set's index).
        let keys = |set: usize| plan.plant(opts.seed.map(|s| set_seed(s, set)));
        let report = |d: &crate::scalar::Encrypted| Some(d.decryption_report());
        let (s, d) = run_sets(system, plan, rec, &p, "encrypted", keys, report)?;
        p.finish();
        note("encrypted", &s);
        stats = Some(s);
        decryption = d;
    }
    let steps = stats.as_ref().map_or(steps, |s| s.steps);
    let mut report = report(system, plan, rec, stats.as_ref(), decryption, steps)?;
    if plan.fleet.robots > 1 {
        fleet_report(system, plan, rec, &mut report, stopped)?;
    }
    Ok(report)
}

/// A fleet's report over every robot of the trace: the per-state maxima,
/// the final tracking errors and the deviation check replace robot 0's,
/// and `fleet` is filled in.
fn fleet_report<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    rec: &Recording,
    report: &mut Report,
    stopped: Vec<StoppedReport>,
) -> Result<(), LoopError> {
    let modes = rec.modes();
    let trace = rec.trace().ok_or(LoopError::NoRobots)?;
    let has = |m: &str| trace.robots.keys().any(|(mode, _)| mode == m);
    if has("encrypted") && has("clear") {
        report.max_abs_encrypted_minus_clear = fleet_state_diff(rec, "encrypted", "clear")?;
    }
    if has("quantized") && has("clear") {
        report.max_abs_quantized_minus_clear = fleet_state_diff(rec, "quantized", "clear")?;
    }
    let n = rec.state_names().len();
    let tracking = |mode: &str| -> Vec<f64> {
        trace
            .robots
            .iter()
            .filter(|((m, _), _)| m == mode)
            .map(|(_, t)| {
                match (
                    system.flat_outputs(t.last_state(n)),
                    system.flat_outputs(&t.last_reference),
                ) {
                    (Ok(z), Ok(r)) => z
                        .iter()
                        .zip(&r)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                        .sqrt(),
                    _ => f64::NAN,
                }
            })
            .collect()
    };
    report.final_tracking_error.clear();
    for m in &modes {
        report
            .final_tracking_error
            .insert(m.to_string(), Spread::of(&tracking(m)).max);
    }
    let mode = if has("encrypted") {
        "encrypted"
    } else {
        "clear"
    };
    let robots = plan.fleet.robots as f64;
    let recorded: std::collections::BTreeSet<usize> = rec.rows().iter().map(|r| r.robot).collect();
    report.fleet = Some(FleetReport {
        robots: plan.fleet.robots,
        robots_per_ciphertext: plan.layout.robots(),
        ciphertext_sets: plan.sets().len(),
        recorded_robots: recorded.len(),
        tracking_error: Spread::of(&tracking(mode)),
        tracking_error_mode: mode.into(),
        max_abs_encrypted_minus_clear: (has("encrypted") && has("clear")).then(|| {
            report
                .max_abs_encrypted_minus_clear
                .values()
                .fold(
                    0.0,
                    |m: f64, &d| {
                        if d.is_nan() { f64::NAN } else { m.max(d) }
                    },
                )
        }),
        bytes_per_robot_per_step: report
            .bytes_per_step
            .map(|b| (b.up + b.down) as f64 / robots),
        time_per_robot_us: report.latency_ms.map(|l| l.p50 * 1e3 / robots),
        stopped,
    });
    Ok(())
}

/// The seed of set `set`'s keys (set 0: the seed itself).
fn set_seed(mut seed: [u8; 32], set: usize) -> [u8; 32] {
    for (b, x) in seed.iter_mut().rev().zip((set as u64).to_le_bytes()) {
        *b ^= x;
    }
    seed
}

/// Every set of the plan's fleet in `mode`, on the worker pool, each with
/// the domain `domain` makes for it, recorded into `rec` in set order
/// (whatever completed, also when a set fails). The sets' statistics are
/// merged as one fleet's: the latencies of every set's samples (they
/// run side by side), its bytes the sum.
fn run_sets<Sys, D, F, R>(
    system: &Sys,
    plan: &Plan,
    rec: &mut Recording,
    progress: &Progress,
    mode: &str,
    domain: F,
    report: R,
) -> Result<(RunStats, Option<DecryptionReport>), LoopError>
where
    Sys: FlatSystem + Sync,
    D: Domain,
    F: Fn(usize) -> Result<D, LoopError> + Sync,
    R: Fn(&D) -> Option<DecryptionReport> + Sync,
{
    let template = rec.empty_like();
    let sets: Vec<(usize, std::ops::Range<usize>)> = plan.sets().into_iter().enumerate().collect();
    let outcomes = par_map(sets, &|(i, set)| {
        let mut own = template.empty_like();
        let outcome = domain(i).and_then(|mut d| {
            let stats = run_set(system, plan, set, &mut d, mode, &mut own, progress, |_| ())?;
            Ok((stats, report(&d)))
        });
        (own, outcome)
    });
    let mut merged: Option<(RunStats, Option<DecryptionReport>)> = None;
    let mut failed = None;
    for (own, outcome) in outcomes {
        rec.absorb(own);
        match outcome {
            Ok((s, d)) => {
                merged = Some(match merged {
                    None => (s, d),
                    Some((m, md)) => (merge_stats(m, s), merge_decryption(md, d)),
                })
            }
            Err(e) => {
                failed.get_or_insert(e);
            }
        }
    }
    match (failed, merged) {
        (Some(e), _) => Err(e),
        (None, Some(m)) => Ok(m),
        (None, None) => Err(LoopError::NoRobots),
    }
}

fn merge_stats(mut a: RunStats, b: RunStats) -> RunStats {
    a.latencies.merge(&b.latencies);
    a.fallback_samples += b.fallback_samples;
    a.deadline_misses += b.deadline_misses;
    a.observer_restarts += b.observer_restarts;
    a.steps = a.steps.max(b.steps);
    a.bytes = SampleBytes {
        reference: a.bytes.reference + b.bytes.reference,
        sample: a.bytes.sample + b.bytes.sample,
        reply: a.bytes.reply + b.bytes.reply,
    };
    a.commands_clipped += b.commands_clipped;
    a.commands_rejected += b.commands_rejected;
    a.stopped.extend(b.stopped);
    a
}

fn merge_decryption(
    a: Option<DecryptionReport>,
    b: Option<DecryptionReport>,
) -> Option<DecryptionReport> {
    match (a, b) {
        (Some(mut a), Some(b)) => {
            a.decryptions += b.decryptions;
            a.rekeys += b.rekeys;
            Some(a)
        }
        (a, b) => a.or(b),
    }
}

/// The report of `plan`'s runs in `rec`; `stats` of the encrypted run, if any.
fn report<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    rec: &Recording,
    stats: Option<&RunStats>,
    decryption: Option<DecryptionReport>,
    steps: usize,
) -> Result<Report, LoopError> {
    let modes = rec.modes();
    // A fleet's rows interleave robots: its comparisons come from the
    // trace (`fleet_report`).
    let fleet = rec.is_fleet();
    let diff = |mode: &str| -> Result<BTreeMap<String, f64>, LoopError> {
        if !fleet && modes.contains(&mode) && modes.contains(&"clear") {
            Ok(max_abs_state_diff(rec, mode, "clear")?)
        } else {
            Ok(BTreeMap::new())
        }
    };
    let mut tracking = BTreeMap::new();
    for mode in rec.modes() {
        tracking.insert(mode.to_string(), final_tracking_error(system, rec, mode)?);
    }
    let params = &plan.params;
    // Nominal sizes: the primes sit within 2^-20 of 2^bits (a "40-bit"
    // prime may be just above 2^40).
    let bits = |p: &[u64]| {
        p.iter()
            .map(|&q| (q as f64).log2().round() as u32)
            .collect::<Vec<u32>>()
    };
    let certificate = super::certify::certificate(system, plan)?;
    let deviation_check = match (stats, certificate.radius_state) {
        (Some(_), Some(radius)) if fleet => Some(fleet_deviation(
            rec,
            "encrypted",
            "clear",
            plan.config.period,
            radius,
        )?),
        (Some(_), Some(radius)) if modes.contains(&"clear") => {
            Some(DeviationCheck::of(rec, "encrypted", "clear", radius)?)
        }
        _ => None,
    };
    Ok(Report {
        system: plan.system.to_string(),
        params: ParamsReport {
            log_n: params.literal().log_n,
            moduli_bits: bits(params.q()),
            special_bits: bits(params.special_primes()),
            log_scale: params.literal().log_scale,
            security_bits: params.security_bits(),
        },
        depth_per_step: plan.depth as u32,
        steps,
        period: plan.config.period,
        latency_ms: stats.and_then(|s| LatencyMs::from_histogram(&s.latencies)),
        bytes_per_step: stats.map(|s| BytesPerStep::from(s.bytes)),
        max_abs_encrypted_minus_clear: diff("encrypted")?,
        max_abs_quantized_minus_clear: diff("quantized")?,
        predicted_error_bound: Some(ErrorBound::Uniform(plan.prediction.error)),
        decryption,
        final_tracking_error: tracking,
        deviation_check,
        commands: stats.map(|s| CommandReport {
            commands_clipped: s.commands_clipped,
            commands_rejected: s.commands_rejected,
        }),
        network: None,
        fleet: None,
        certificate: Some(serde_json::to_value(certificate)?),
    })
}

/// ‖h(x) − h(x_ref)‖ at the last sample of `mode`: the flat-output error.
fn final_tracking_error<Sys: FlatSystem>(
    system: &Sys,
    rec: &Recording,
    mode: &str,
) -> Result<f64, LoopError> {
    let Some(last) = rec.mode_rows(mode).last() else {
        return Ok(f64::NAN);
    };
    let z = system.flat_outputs(&last.state)?;
    let z_ref = system.flat_outputs(&last.reference)?;
    Ok(z.iter()
        .zip(&z_ref)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt())
}
