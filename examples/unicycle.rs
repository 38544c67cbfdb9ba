//! The paper's mobile robot through the library API: plan the loop once,
//! then run the one generic loop `closed_loop::run::run` with two domains
//! (clear and CKKS), and compare tracking and the encrypted − clear deviation
//! with what the plan's `Bound` dry run predicted.
//! Run: `cargo run --release --example unicycle` (a few seconds).

use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::output::report::{final_tracking_error, max_abs_state_diff};
use flatcrypt::closed_loop::run::run;
use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::Clear;
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    // 1. Plan once: the paper's Section IV sampled at T = 10 ms over 2 s
    //    (unit circle, poles (−1, −3) / (−4, −6), encrypted gains, Euler on
    //    the cloud, observer started at the first measurement). The plan
    //    designs the gains, finds the depth of one sample with a `Bound`
    //    dry run, picks the CKKS chain for it, and predicts the error of
    //    every value the cloud returns over the horizon.
    let system = Unicycle::default();
    let plan = Plan::new(
        &system,
        &PlanOptions {
            config: LoopConfig {
                horizon: 2.0,
                ..LoopConfig::default()
            },
            ..PlanOptions::default()
        },
    )?;
    println!(
        "plan: depth {} per sample -> N = 2^{}, {} primes, {} bits secure, {} lanes; \
         each decrypted cloud output within {:.2e} of its exact value",
        plan.depth,
        plan.params.literal().log_n,
        plan.params.q().len(),
        plan.params.security_bits(),
        plan.layout.lanes(),
        plan.prediction.error
    );

    // 2. The same loop twice: in the clear, and on CKKS ciphertexts with the
    //    plan's slot layout, every decryption noise-flooded (IND-CPA-D).
    //    Seeded keys make the run reproducible and are for that reason
    //    INSECURE; `plan.plant(None)` draws keys from the OS.
    let info = system.info();
    let refs = info.states.iter().map(|s| format!("{s}_ref"));
    let mut rec = Recording::new(
        info.states.iter().copied(),
        refs,
        info.inputs.iter().copied(),
    )?;
    let quiet = Progress::new(0, "", true);
    run(
        &system,
        &plan,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &quiet,
        |_| (),
    )?;
    let mut plant = plan.plant(Some([1; 32]))?;
    let stats = run(
        &system,
        &plan,
        &mut plant,
        "encrypted",
        &mut rec,
        &quiet,
        |_| (),
    )?;

    // 3. What it cost and how close the two runs stayed.
    println!(
        "encrypted: {} samples, median {:.1} ms per sample, {} B up / {} B down per sample",
        stats.steps,
        stats.latencies.percentile_ms(0.5).unwrap_or(f64::NAN),
        stats.bytes.up(),
        stats.bytes.down()
    );
    let pairs = [("x", "x_ref"), ("y", "y_ref")];
    for mode in ["clear", "encrypted"] {
        println!(
            "{mode}: tracking error at 2 s {:.3e}",
            final_tracking_error(&rec, mode, &pairs)?
        );
    }
    for (state, d) in max_abs_state_diff(&rec, "encrypted", "clear")? {
        println!("max |encrypted − clear| {state:>5}: {d:.2e}");
    }
    Ok(())
}
