//! `flatcrypt simulate`: the loop in every requested mode, side by side,
//! with the trajectory, Figure 2 and a report written to one directory.

use super::error::LoopError;
use super::output::latency::LatencyMs;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::output::report::{
    BytesPerStep, DeviationCheck, ErrorBound, ParamsReport, Report, max_abs_state_diff,
};
use super::output::report::{CommandReport, NetworkReport};
use super::plan::{Plan, PlanOptions};
use super::run::{RunStats, run, run_over};
use super::session::{CloudLink, Remote};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use crate::scalar::{Clear, DecryptionReport, Quantized};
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
pub fn simulate<Sys: FlatSystem>(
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

/// Rows per mode an endless run keeps in memory (thinned evenly over the
/// run) for its figures and report; every row is in `trajectory.csv`.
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
    let csv = opts.out.join("trajectory.csv");
    // Rows go to the file as they come; an endless run keeps a thinned
    // subset in memory for the figures and the report.
    let keep = if plan.config.is_endless() {
        ENDLESS_ROWS_KEPT
    } else {
        usize::MAX
    };
    let mut rec = Recording::new(
        info.states.iter().copied(),
        refs,
        info.inputs.iter().copied(),
    )?
    .streaming(&csv, keep)?;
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

fn run_modes<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    opts: &SimulateOptions,
    rec: &mut Recording,
) -> Result<Report, LoopError> {
    let bar = |label: &str| Progress::new(plan.steps() as u64, label, opts.quiet);
    // An endless run is one mode: nothing would follow it.
    let endless = plan.config.is_endless();
    if endless && matches!(opts.mode, Mode::All | Mode::Quantized) {
        return Err(LoopError::EndlessModes);
    }
    let mut steps = 0;
    if !endless || opts.mode == Mode::Clear {
        let p = bar("clear");
        steps = run(
            system,
            plan,
            &mut Clear::default(),
            "clear",
            rec,
            &p,
            |_| (),
        )?
        .steps;
        p.finish();
    }

    let mut stats = None;
    let mut decryption = None;
    if opts.mode.quantized() {
        let p = bar("quantized");
        let mut q = Quantized::new(plan.config.frac_bits);
        run(system, plan, &mut q, "quantized", rec, &p, |_| ())?;
        p.finish();
    }
    if opts.mode.encrypted() {
        let mut domain = plan.plant(opts.seed)?;
        let p = bar("encrypted");
        stats = Some(run(
            system,
            plan,
            &mut domain,
            "encrypted",
            rec,
            &p,
            |_| (),
        )?);
        p.finish();
        decryption = Some(domain.decryption_report());
    }
    let steps = stats.as_ref().map_or(steps, |s| s.steps);
    report(system, plan, rec, stats.as_ref(), decryption, steps)
}

/// The report of `plan`'s runs in `rec` (`steps` samples each); `stats` of
/// the encrypted run, if any.
fn report<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    rec: &Recording,
    stats: Option<&RunStats>,
    decryption: Option<DecryptionReport>,
    steps: usize,
) -> Result<Report, LoopError> {
    let modes = rec.modes();
    let diff = |mode: &str| -> Result<BTreeMap<String, f64>, LoopError> {
        if modes.contains(&mode) && modes.contains(&"clear") {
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
