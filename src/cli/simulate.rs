//! `flatcrypt simulate <system>`: the paper's experiment, end to end.

use super::loop_args::LoopArgs;
use crate::closed_loop::{Mode, SimulateOptions, simulate_builtin};
use std::path::PathBuf;

/// Options of `flatcrypt simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system (see `flatcrypt systems`).
    pub system: String,
    /// Runs to perform besides the clear reference.
    #[arg(long, value_enum, default_value_t = Mode::default())]
    pub mode: Mode,
    /// The loop.
    #[command(flatten)]
    pub run: LoopArgs,
    /// The worker pool.
    #[command(flatten)]
    pub threads: super::threads::Threads,
    /// Output directory (default out/<system>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    a.threads.apply()?;
    let info = crate::flat::systems::by_name(&a.system)?;
    let opts = SimulateOptions {
        mode: a.mode,
        plan: a.run.plan_options(info.orders, info.flat_outputs.len())?,
        out: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&a.system)),
        quiet: a.quiet,
        seed: None,
    };
    super::stop::on_signal_finish_the_run()?;
    let sim = crate::math::par::install(|| simulate_builtin(&a.system, &opts))?;
    let r = &sim.report;
    println!(
        "{}: {} steps of {} s, N = 2^{}, {} bits secure, depth {} per step",
        r.system, r.steps, r.period, r.params.log_n, r.params.security_bits, r.depth_per_step
    );
    if let (Some(l), Some(b)) = (&r.latency_ms, &r.bytes_per_step) {
        println!(
            "encrypted step: p50 {:.2} ms, p99 {:.2} ms; {} bytes up, {} bytes down",
            l.p50, l.p99, b.up, b.down
        );
    }
    if let Some(d) = &r.decryption {
        if d.flooded {
            println!(
                "decryptions flooded: {} statistical bits, budget {} per key, {} decryptions, {} re-keys",
                d.stat_bits, d.budget, d.decryptions, d.rekeys
            );
        } else {
            println!("decryptions UNFLOODED: INSECURE once commands are observable (IND-CPA-D)");
        }
    }
    if let Some(f) = &r.fleet {
        println!(
            "fleet: {} robots, {} per ciphertext, {} ciphertext set(s), {} recorded",
            f.robots, f.robots_per_ciphertext, f.ciphertext_sets, f.recorded_robots
        );
        if let (Some(b), Some(t)) = (f.bytes_per_robot_per_step, f.time_per_robot_us) {
            println!("fleet sample per robot: {b:.0} bytes, {t:.2} us (p50 / robots)");
        }
        if let Some(d) = f.max_abs_encrypted_minus_clear {
            println!("fleet max |encrypted - clear| over every robot and state: {d:.2e}");
        }
        let e = &f.tracking_error;
        println!(
            "fleet final tracking error ({}): p50 {:.2e}, p99 {:.2e}, max {:.2e}",
            f.tracking_error_mode, e.p50, e.p99, e.max
        );
        for s in &f.stopped {
            eprintln!(
                "robot {} stopped ({}, t = {:.3} s): {}",
                s.robot, s.mode, s.t, s.reason
            );
        }
    }
    for (state, d) in &r.max_abs_encrypted_minus_clear {
        println!("max |encrypted - clear| {state}: {d:.2e}");
    }
    for (mode, e) in &r.final_tracking_error {
        println!("final tracking error ({mode}): {e:.2e}");
    }
    for f in &sim.files {
        println!("wrote {}", f.display());
    }
    if let Some(c) = &sim.report.commands
        && c.commands_clipped + c.commands_rejected > 0
    {
        eprintln!(
            "warning: {} decrypted commands saturated to the input limits, {} not finite and replaced by the held input",
            c.commands_clipped, c.commands_rejected
        );
    }
    if let Some(check) = &r.deviation_check {
        match check.bound_violated {
            None => println!(
                "max ||x_encrypted - x_clear|| {:.2e} within the certified radius {:.2e}",
                check.measured, check.predicted
            ),
            Some(t) => {
                return Err(format!(
                    "the encrypted run left the certified radius {:.2e} at t = {t:.3} s \
                     (max deviation {:.2e}); see report.json",
                    check.predicted, check.measured
                )
                .into());
            }
        }
    }
    Ok(())
}
