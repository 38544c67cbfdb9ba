//! `flatcrypt simulate <system>`: the paper's experiment, end to end.

use crate::closed_loop::params::ParamsChoice;
use crate::closed_loop::simulate::{Mode, SimulateOptions, simulate};
use crate::closed_loop::{LoopConfig, ObserverInit};
use crate::control::Integrator;
use crate::flat::Reference;
use std::path::PathBuf;

/// Options of `flatcrypt simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system (see `flatcrypt systems`).
    pub system: String,
    /// clear, quantized, encrypted or all.
    #[arg(long, default_value = "all")]
    pub mode: String,
    /// Simulated time in seconds.
    #[arg(long, default_value_t = 15.0)]
    pub horizon: f64,
    /// Sample period in seconds.
    #[arg(long, default_value_t = 0.01)]
    pub period: f64,
    /// Observer integrator on the cloud: euler, heun or rk4.
    #[arg(long, default_value = "euler")]
    pub integrator: Integrator,
    /// Observer start: measured (ẑ(0) = first measurement) or zero (the paper's).
    #[arg(long, default_value = "measured")]
    pub observer_init: String,
    /// CKKS parameters: seed (N = 2^14, Δ = 2^40) or auto (smallest secure ring for the depth).
    #[arg(long, default_value = "seed")]
    pub params: String,
    /// Reference: circle (the paper's), eight, or rest (rest to rest, 0 → 1 over 10 s).
    #[arg(long, default_value = "circle")]
    pub reference: String,
    /// log2 of the CKKS scale Δ (primes of as many bits).
    #[arg(long, default_value_t = 40)]
    pub scale: u32,
    /// Gains known to the cloud in the clear instead of encrypted.
    #[arg(long)]
    pub clear_gains: bool,
    /// One value per ciphertext instead of the chains packed into slots.
    #[arg(long)]
    pub no_packing: bool,
    /// Fractional bits of the quantized run.
    #[arg(long, default_value_t = 24)]
    pub frac_bits: u32,
    /// Output directory (default out/<system>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub(super) fn params_choice(s: &str) -> Result<ParamsChoice, String> {
    match s {
        "seed" => Ok(ParamsChoice::Seed),
        "auto" => Ok(ParamsChoice::Auto),
        other => Err(format!("unknown --params {other:?} (seed, auto)")),
    }
}

fn reference(s: &str, flat_outputs: usize) -> Result<Reference, String> {
    match s {
        "circle" => Ok(Reference::paper_circle()),
        "eight" => Ok(Reference::figure_eight([0.0, 0.0], 1.0, 0.5)),
        "rest" => Ok(Reference::rest_to_rest(
            vec![0.0; flat_outputs],
            vec![1.0; flat_outputs],
            0.0,
            10.0,
            4,
        )),
        other => Err(format!(
            "unknown --reference {other:?} (circle, eight, rest)"
        )),
    }
}

/// The options as the library takes them.
pub(super) fn options(a: &Args) -> Result<SimulateOptions, Box<dyn std::error::Error>> {
    let info = crate::flat::systems::by_name(&a.system)?;
    let mode = match a.mode.as_str() {
        "clear" => Mode::Clear,
        "quantized" => Mode::Quantized,
        "encrypted" => Mode::Encrypted,
        "all" => Mode::All,
        other => {
            return Err(
                format!("unknown --mode {other:?} (clear, quantized, encrypted, all)").into(),
            );
        }
    };
    let observer_init = match a.observer_init.as_str() {
        "measured" => ObserverInit::Measured,
        "zero" => ObserverInit::Zero,
        other => return Err(format!("unknown --observer-init {other:?} (measured, zero)").into()),
    };
    Ok(SimulateOptions {
        system: a.system.clone(),
        mode,
        config: LoopConfig {
            horizon: a.horizon,
            period: a.period,
            integrator: a.integrator,
            observer_init,
            reference: reference(&a.reference, info.flat_outputs.len())?,
            encrypted_gains: !a.clear_gains,
            frac_bits: a.frac_bits,
            pack_chains: !a.no_packing,
            ..LoopConfig::default()
        },
        params: params_choice(&a.params)?,
        log_scale: a.scale,
        out: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&a.system)),
        quiet: a.quiet,
        seed: None,
    })
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let opts = options(&a)?;
    let sim = simulate(&opts)?;
    let r = &sim.report;
    println!(
        "{}: {} steps of {} s, N = 2^{}, {} bits secure, depth {} per step",
        r.system, r.steps, r.period, r.params.log_n, r.params.security_bits, r.depth_per_step
    );
    println!(
        "encrypted step: p50 {:.2} ms, p99 {:.2} ms; {} bytes up, {} bytes down",
        r.latency_ms.p50, r.latency_ms.p99, r.bytes_per_step.up, r.bytes_per_step.down
    );
    for (state, d) in &r.max_abs_encrypted_minus_clear {
        println!("max |encrypted - clear| {state}: {d:.2e}");
    }
    for (mode, e) in &r.final_tracking_error {
        println!("final tracking error ({mode}): {e:.2e}");
    }
    for f in &sim.files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
