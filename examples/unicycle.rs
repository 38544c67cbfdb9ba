//! The paper's mobile robot through the library API: the one generic loop
//! `closed_loop::run::run`, driven by three domains (clear, noise bound,
//! CKKS), then the tracking error and the encrypted − clear deviation.
//! Run: `cargo run --release --example unicycle` (about half a minute).

use flatcrypt::closed_loop::LoopConfig;
use flatcrypt::closed_loop::cloud::Downlink;
use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::output::report::{final_tracking_error, max_abs_state_diff};
use flatcrypt::closed_loop::params::ParamsChoice;
use flatcrypt::closed_loop::run::run;
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::{Bound, Clear, Encrypted, FreshEncryption, NoiseModel, Predicted};
use std::error::Error;

/// An empty recording with the unicycle's columns.
fn recording(system: &Unicycle) -> Result<Recording, Box<dyn Error>> {
    let info = system.info();
    let refs = info.states.iter().map(|s| format!("{s}_ref"));
    Ok(Recording::new(
        info.states.iter().copied(),
        refs,
        info.inputs.iter().copied(),
    )?)
}

/// The largest of `f` over every value the cloud returned.
fn worst(d: &Downlink<Bound>, f: impl Fn(&Bound) -> Option<f64>) -> f64 {
    d.z_hat
        .iter()
        .chain(&d.input)
        .filter_map(f)
        .fold(0.0, f64::max)
}

fn main() -> Result<(), Box<dyn Error>> {
    // The paper's Section IV, sampled at T = 10 ms (`LoopConfig::default`):
    // unit circle, poles (−1, −3) / (−4, −6), encrypted gains, Euler on the
    // cloud, observer started at the first measurement. The CKKS loop runs
    // over 2 s here, one value per ciphertext, to keep the example short
    // (timings: docs/performance.md); clear and the bound run over the
    // paper's 15 s.
    let system = Unicycle::default();
    let paper = LoopConfig::default();
    let short = LoopConfig {
        horizon: 2.0,
        ..paper.clone()
    };
    let quiet = Progress::new(0, "", true);
    let pairs = [("x", "x_ref"), ("y", "y_ref")];

    // 1. Depth first: a `Bound` dry run of one sample on a generous chain
    //    gives the levels a sample needs (rescales, plus one for a product
    //    still pending when it is decrypted). The plant refreshes ẑ every
    //    sample, so this does not grow with the horizon; the chain gets
    //    exactly that many 40-bit primes.
    let one = LoopConfig {
        horizon: paper.period,
        ..paper.clone()
    };
    let generous = NoiseModel::from_params(
        &ParamsChoice::Seed.params(6, 40)?,
        FreshEncryption::SecretKey,
    )?;
    let mut depth = 0.0f64;
    run(
        &system,
        &one,
        &mut Predicted::new(generous),
        "bound",
        &mut recording(&system)?,
        &quiet,
        |d| depth = depth.max(worst(d, |b| b.levels_needed().ok().map(|l| l as f64))),
    )?;
    let params = ParamsChoice::Seed.params(depth as usize, 40)?;
    println!(
        "depth {depth} per sample -> N = 2^{}, {} primes, {} bits secure",
        params.literal().log_n,
        params.q().len(),
        params.security_bits()
    );

    // 2. Clear over 15 s: the reference loop.
    let mut rec = recording(&system)?;
    run(
        &system,
        &paper,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &quiet,
        |_| (),
    )?;
    println!(
        "clear, 15 s: final tracking error {:.2e}",
        final_tracking_error(&rec, "clear", &pairs)?
    );

    // 3. Bound over 15 s under the chosen parameters: a worst-case bound on
    //    the CKKS error of every value the cloud returns, before anything is
    //    encrypted.
    let model = NoiseModel::from_params(&params, FreshEncryption::SecretKey)?;
    let mut bound = 0.0f64;
    run(
        &system,
        &paper,
        &mut Predicted::new(model),
        "bound",
        &mut rec,
        &quiet,
        |d| bound = bound.max(worst(d, |b| b.error().ok())),
    )?;
    println!("bound, 15 s: each decrypted cloud output within {bound:.2e} of its exact value");

    // 4. CKKS over 2 s, next to a clear run of the same length. Seeded keys
    //    make the run reproducible and are for that reason INSECURE;
    //    `Encrypted::generate` draws keys from the OS.
    let mut rec = recording(&system)?;
    run(
        &system,
        &short,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &quiet,
        |_| (),
    )?;
    let mut plant = Encrypted::from_seed_insecure(&params, [1; 32], 1, &[])?;
    let stats = run(
        &system,
        &short,
        &mut plant,
        "encrypted",
        &mut rec,
        &quiet,
        |_| (),
    )?;
    let mut ms: Vec<f64> = stats
        .latencies
        .iter()
        .map(|d| d.as_secs_f64() * 1e3)
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "encrypted, 2 s: {} samples, median {:.0} ms per sample, {} B up / {} B down per sample",
        stats.steps,
        ms[ms.len() / 2],
        stats.bytes_up,
        stats.bytes_down
    );
    for mode in ["clear", "encrypted"] {
        println!(
            "{mode}, 2 s: tracking error {:.3e}",
            final_tracking_error(&rec, mode, &pairs)?
        );
    }
    for (state, d) in max_abs_state_diff(&rec, "encrypted", "clear")? {
        println!("max |encrypted − clear| {state:>5}: {d:.2e}");
    }
    Ok(())
}
