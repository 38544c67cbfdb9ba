//! A point mass in the plane through the one-call API:
//! `closed_loop::simulate::simulate` runs clear, fixed point, CKKS and the
//! `Bound` dry run side by side, writes the trajectory, the report and (with
//! the default `plots` feature) the figures, and returns the report.
//! Run: `cargo run --release --example double_integrator` (about half a minute).

use flatcrypt::closed_loop::LoopConfig;
use flatcrypt::closed_loop::params::ParamsChoice;
use flatcrypt::closed_loop::simulate::{Mode, SimulateOptions, simulate};
use flatcrypt::flat::Reference;
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    // The double integrator is its own Brunovsky form: no features, the
    // cloud returns v itself. Start 0.5 off the reference in x and y (the
    // loop's default for systems other than the unicycle), track a
    // figure eight over 2 s, which keeps the example quick (what an
    // encrypted sample costs is measured in docs/performance.md).
    let out = std::env::temp_dir().join("flatcrypt-double-integrator");
    let opts = SimulateOptions {
        system: "double-integrator".into(),
        mode: Mode::All,
        config: LoopConfig {
            horizon: 2.0,
            reference: Reference::FigureEight {
                center: [0.0, 0.0],
                size: 1.0,
                rate: 0.5,
            },
            ..LoopConfig::default()
        },
        // The smallest 128-bit-secure ring for the depth the dry run finds.
        params: ParamsChoice::Auto,
        log_scale: 40,
        out,
        quiet: true,
        // Reproducible keys: INSECURE, for examples and tests only.
        seed: Some([2; 32]),
    };
    let sim = simulate(&opts)?;
    let r = &sim.report;
    println!(
        "{}: {} samples of {} s, N = 2^{}, {} bits secure, depth {} per sample",
        r.system, r.steps, r.period, r.params.log_n, r.params.security_bits, r.depth_per_step
    );
    for (mode, e) in &r.final_tracking_error {
        println!("tracking error at 2 s ({mode}): {e:.3e}");
    }
    for (state, d) in &r.max_abs_encrypted_minus_clear {
        println!("max |encrypted − clear| {state}: {d:.2e}");
    }
    for (state, d) in &r.max_abs_quantized_minus_clear {
        println!("max |quantized − clear| {state}: {d:.2e}");
    }
    println!(
        "predicted per-sample error bound: {:?}",
        r.predicted_error_bound
    );
    println!(
        "encrypted step p50 {:.1} ms; {} B up, {} B down per sample",
        r.latency_ms.p50, r.bytes_per_step.up, r.bytes_per_step.down
    );
    for f in &sim.files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
