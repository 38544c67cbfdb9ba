//! The paper's mobile robot through the library API: the generic loop
//! `closed_loop::run::run` driven by three domains (clear, noise bound,
//! CKKS), then the tracking error and the encrypted − clear deviation.
//! Run: `cargo run --release --example unicycle` (about half a minute).

use flatcrypt::closed_loop::LoopConfig;
use flatcrypt::closed_loop::params::{ParamsChoice, choose};
use flatcrypt::closed_loop::progress::Progress;
use flatcrypt::closed_loop::record::Recording;
use flatcrypt::closed_loop::report::{final_tracking_error, max_abs_state_diff};
use flatcrypt::closed_loop::run::run;
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::{Bound, Clear, Encrypted, FreshEncryption, NoiseModel, Predicted};
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    // The paper's Section IV, sampled at T = 10 ms (LoopConfig::default):
    // unit circle, poles (−1, −3) / (−4, −6), encrypted gains, Euler on the
    // cloud, observer started at the first measurement. The encrypted step
    // takes ~0.1 s, so this example runs the CKKS loop over 2 s only.
    let system = Unicycle::default();
    let info = system.info();
    let long = LoopConfig::default();
    let short = LoopConfig {
        horizon: 2.0,
        ..LoopConfig::default()
    };
    let refs = info.states.iter().map(|s| format!("{s}_ref"));
    let mut rec = Recording::new(info.states.iter().copied(), refs, info.inputs.iter().copied())?;
    let quiet = Progress::new(0, "", true);

    // 1. Dry run with `Bound` on one sample: the depth the loop consumes per
    //    sample decides the modulus chain (the plant refreshes ẑ each sample,
    //    so the depth does not grow with the horizon).
    let probe = LoopConfig {
        horizon: long.period,
        ..long.clone()
    };
    let generous = choose(ParamsChoice::Seed, 8)?;
    let model = NoiseModel::from_params(&generous, FreshEncryption::SecretKey)?;
    let top = model.top_level();
    let mut depth = 0;
    let mut scratch = rec.clone();
    run(&system, &probe, &mut Predicted::new(model), "probe", &mut scratch, &quiet,
        |d| depth = d.z_hat.iter().chain(&d.input).filter_map(|b| b.level().ok()).map(|l| top - l).max().unwrap_or(0))?;
    let params = choose(ParamsChoice::Seed, depth)?;
    println!(
        "depth {depth} per sample -> N = 2^{}, {} primes, {} bits secure",
        params.literal().log_n,
        params.q().len(),
        params.security_bits()
    );

    // 2. Clear over the paper's 15 s: the reference run.
    run(&system, &long, &mut Clear::default(), "clear", &mut rec, &quiet, |_| ())?;
    let pairs = [("x", "x_ref"), ("y", "y_ref")];
    println!("clear, 15 s: final tracking error {:.2e}", final_tracking_error(&rec, "clear", &pairs)?);

    // 3. Bound over 15 s, under the chosen parameters: the worst-case error
    //    of every value the cloud returns, before anything is encrypted.
    let mut worst = 0.0f64;
    let model = NoiseModel::from_params(&params, FreshEncryption::SecretKey)?;
    run(&system, &long, &mut Predicted::new(model), "bound", &mut scratch, &quiet,
        |d| worst = d.z_hat.iter().chain(&d.input).filter_map(|b: &Bound| b.error().ok()).fold(worst, f64::max))?;
    println!("bound, 15 s: every decrypted cloud output within {worst:.2e} of its exact value");

    // 4. CKKS over 2 s. Seeded keys make the run reproducible and are for
    //    that reason INSECURE; `Encrypted::generate` draws keys from the OS.
    let mut plant = Encrypted::from_seed_insecure(&params, [1; 32], 1, &[])?;
    let mut short_rec = Recording::new(info.states.iter().copied(), info.states.iter().map(|s| format!("{s}_ref")), info.inputs.iter().copied())?;
    run(&system, &short, &mut Clear::default(), "clear", &mut short_rec, &quiet, |_| ())?;
    let stats = run(&system, &short, &mut plant, "encrypted", &mut short_rec, &quiet, |_| ())?;
    let mut ms: Vec<f64> = stats.latencies.iter().map(|d| d.as_secs_f64() * 1e3).collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "encrypted, 2 s: {} samples, median step {:.1} ms, {} B up / {} B down per sample",
        stats.steps,
        ms[ms.len() / 2],
        stats.bytes_up,
        stats.bytes_down
    );
    for (mode, horizon) in [("clear", 2.0), ("encrypted", 2.0)] {
        println!(
            "{mode}, {horizon} s: tracking error {:.3e}",
            final_tracking_error(&short_rec, mode, &pairs)?
        );
    }
    for (state, d) in max_abs_state_diff(&short_rec, "encrypted", "clear")? {
        println!("max |encrypted − clear| {state:>5}: {d:.2e}");
    }
    Ok(())
}
