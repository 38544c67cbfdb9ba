//! `flatcrypt simulate`: the loop in every requested mode, side by side,
//! with the trajectory, Figure 2 and a report written to one directory.

use super::config::LoopConfig;
use super::error::LoopError;
use super::output::latency::LatencyMs;
use super::output::progress::Progress;
use super::output::record::Recording;
use super::output::report::{BytesPerStep, ErrorBound, ParamsReport, Report, max_abs_state_diff};
use super::params::ParamsChoice;
use super::predict::{plan, predict};
use super::run::{RunStats, run};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use crate::scalar::{Clear, Encrypted, Quantized};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Which runs `simulate` performs (the `Bound` dry run always runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// f64 only.
    Clear,
    /// f64 and fixed point.
    Quantized,
    /// f64 and CKKS.
    Encrypted,
    /// All of them.
    All,
}

/// Everything `simulate` needs.
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    /// Built-in system name.
    pub system: String,
    /// Runs to perform.
    pub mode: Mode,
    /// Loop options.
    pub config: LoopConfig,
    /// CKKS parameter choice.
    pub params: ParamsChoice,
    /// log2 of the CKKS scale Δ (40 in the paper).
    pub log_scale: u32,
    /// Output directory.
    pub out: PathBuf,
    /// No progress bar.
    pub quiet: bool,
    /// Deterministic keys and noise (reproducible runs; INSECURE).
    pub seed: Option<[u8; 32]>,
}

/// What `simulate` wrote and measured.
#[derive(Debug)]
pub struct Simulation {
    /// The report (also in `report.json`).
    pub report: Report,
    /// The recorded trajectories of every mode.
    pub recording: Recording,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// Runs the simulation, writing what was recorded even when a run fails.
pub fn simulate(opts: &SimulateOptions) -> Result<Simulation, LoopError> {
    visit(&opts.system, Visitor(opts))?
}

struct Visitor<'a>(&'a SimulateOptions);

impl SystemVisitor for Visitor<'_> {
    type Output = Result<Simulation, LoopError>;
    fn visit<Sys: FlatSystem>(self, system: &Sys) -> Self::Output {
        simulate_system(system, self.0)
    }
}

fn simulate_system<Sys: FlatSystem>(
    system: &Sys,
    opts: &SimulateOptions,
) -> Result<Simulation, LoopError> {
    let info = system.info();
    let cfg = &opts.config;
    if !(cfg.period > 0.0 && cfg.horizon > 0.0 && cfg.period.is_finite() && cfg.horizon.is_finite())
    {
        return Err(LoopError::Option(format!(
            "horizon ({}) and period ({}) must be positive and finite",
            cfg.horizon, cfg.period
        )));
    }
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
    let csv = opts.out.join("trajectory.csv");
    let outcome = run_modes(system, opts, &mut rec);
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
        report,
        recording: rec,
        files,
    })
}

fn run_modes<Sys: FlatSystem>(
    system: &Sys,
    opts: &SimulateOptions,
    rec: &mut Recording,
) -> Result<Report, LoopError> {
    let cfg = &opts.config;
    let info = system.info();
    let (params, depth) = plan(system, cfg, opts.params, opts.log_scale)?;

    let bar = |label: &str| Progress::new(cfg.steps() as u64, label, opts.quiet);
    let p = bar("clear");
    run(system, cfg, &mut Clear::default(), "clear", rec, &p, |_| ())?;
    p.finish();
    let prediction = predict(system, cfg, &params)?;
    let predicted = prediction.error;

    let mut stats = RunStats::default();
    if matches!(opts.mode, Mode::Quantized | Mode::All) {
        let p = bar("quantized");
        let mut q = Quantized::new(cfg.frac_bits);
        run(system, cfg, &mut q, "quantized", rec, &p, |_| ())?;
        p.finish();
    }
    if matches!(opts.mode, Mode::Encrypted | Mode::All) {
        let lanes =
            super::layout::lanes_for(cfg.pack_chains, info.orders, info.cloud_outputs.len());
        let mut domain = match opts.seed {
            Some(seed) => Encrypted::from_seed_insecure(&params, seed, lanes, &[]),
            None => Encrypted::generate(&params, lanes, &[]),
        }
        .map_err(|e| LoopError::Crypto(e.to_string()))?;
        // The dry run bounds every value the cloud returns.
        domain.compact_downlink(prediction.magnitude);
        let p = bar("encrypted");
        stats = run(system, cfg, &mut domain, "encrypted", rec, &p, |_| ())?;
        p.finish();
    }

    let diff = |mode: &str| -> Result<BTreeMap<String, f64>, LoopError> {
        if rec.modes().contains(&mode) {
            Ok(max_abs_state_diff(rec, mode, "clear")?)
        } else {
            Ok(BTreeMap::new())
        }
    };
    let mut tracking = BTreeMap::new();
    for mode in rec.modes() {
        tracking.insert(mode.to_string(), final_tracking_error(system, rec, mode)?);
    }
    let lit = params.literal();
    // Nominal sizes: the primes sit within 2^-20 of 2^bits (a "40-bit"
    // prime may be just above 2^40).
    let bits = |p: &[u64]| {
        p.iter()
            .map(|&q| (q as f64).log2().round() as u32)
            .collect::<Vec<u32>>()
    };
    Ok(Report {
        system: info.name.to_string(),
        params: ParamsReport {
            log_n: lit.log_n,
            moduli_bits: bits(params.q()),
            special_bits: bits(params.special_primes()),
            log_scale: lit.log_scale,
            security_bits: params.security_bits(),
        },
        depth_per_step: depth as u32,
        steps: cfg.steps(),
        period: cfg.period,
        latency_ms: LatencyMs::from_durations(&stats.latencies)
            .unwrap_or(LatencyMs { p50: 0.0, p99: 0.0 }),
        bytes_per_step: BytesPerStep {
            up: stats.bytes_up as u64,
            down: stats.bytes_down as u64,
        },
        max_abs_encrypted_minus_clear: diff("encrypted")?,
        max_abs_quantized_minus_clear: diff("quantized")?,
        predicted_error_bound: Some(ErrorBound::Uniform(predicted)),
        final_tracking_error: tracking,
        certificate: Some(
            serde_json::to_value(super::certify::certificate_at(
                system, cfg, &params, predicted,
            )?)
            .map_err(|e| LoopError::Crypto(format!("certificate: {e}")))?,
        ),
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
