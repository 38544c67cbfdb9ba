//! The paper's experiment end to end: the sampled encrypted loop tracks the
//! clear one, every mode tracks the circle, the paper's ẑ(0) = 0 hits the
//! singularity of eq. (30), and the encrypted-minus-clear error of the
//! Brunovsky state stays inside the certified sampled radius.

use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::{
    CkksOptions, LoopConfig, LoopError, Mode, ObserverInit, PlanOptions, SimulateOptions,
    Simulation, simulate_builtin as simulate,
};
use flatcrypt::flat::systems::{DoubleIntegrator, Unicycle};
use flatcrypt::flat::{FlatSystem, brunovsky_state};
use flatcrypt::scalar::Decryption;
use std::path::PathBuf;

fn out(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("flatcrypt-test-{}-{name}", std::process::id()))
}

fn options(system: &str, mode: Mode, horizon: f64, log_scale: u32) -> SimulateOptions {
    SimulateOptions {
        mode,
        plan: PlanOptions {
            config: LoopConfig {
                horizon,
                ..LoopConfig::default()
            },
            ckks: CkksOptions {
                log_scale,
                ..CkksOptions::default()
            },
            ..PlanOptions::default()
        },
        out: out(&format!("{system}-{horizon}-{log_scale}")),
        quiet: true,
        seed: Some([3; 32]), // reproducible test keys (insecure by construction)
    }
}

/// max over samples of ‖e_enc − e_clear‖₂ for e = (z − z_ref, z − ẑ): the
/// error coordinates of the certificate, z from the recorded plant state.
fn brunovsky_deviation<Sys: FlatSystem>(system: &Sys, rec: &Recording) -> f64 {
    let z = |mode: &str| -> Vec<Vec<f64>> {
        rec.mode_rows(mode)
            .map(|r| brunovsky_state(system, &r.state, &r.input).unwrap())
            .collect()
    };
    let (enc, clear) = (z("encrypted"), z("clear"));
    enc.iter()
        .zip(&clear)
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

fn certified_radius(sim: &Simulation) -> f64 {
    sim.report.certificate.as_ref().unwrap()["radius_sampled"]
        .as_f64()
        .unwrap()
}

/// `options` with the paper's exact decryption: INSECURE once commands are
/// observable (docs/security.md), kept to reproduce the paper's numbers.
fn unflooded(mut o: SimulateOptions) -> SimulateOptions {
    o.plan.config.decryption = Decryption::UnfloodedInsecure;
    o
}

#[test]
fn encrypted_loop_tracks_the_clear_one_at_the_papers_parameters() {
    let sim = simulate(
        "unicycle",
        &unflooded(options("unicycle", Mode::All, 15.0, 40)),
    )
    .unwrap();
    let r = &sim.report;
    assert!(!r.decryption.unwrap().flooded);
    assert_eq!((r.params.log_n, r.params.log_scale), (14, 40));
    assert!(r.params.security_bits >= 128);
    for state in ["x", "y", "theta"] {
        let d = r.max_abs_encrypted_minus_clear[state];
        assert!(d < 1e-5, "|encrypted − clear| on {state} = {d:e}");
    }
    for (mode, e) in &r.final_tracking_error {
        assert!(*e < 1e-2, "{mode} tracking error {e:e} at 15 s");
    }
    // The trajectory deviation stays inside what the noise bounds certify.
    let deviation = brunovsky_deviation(&Unicycle::default(), &sim.recording);
    let radius = certified_radius(&sim);
    assert!(
        deviation > 0.0 && deviation <= radius,
        "{deviation:e} vs radius {radius:e}"
    );
    assert!(sim.files.iter().all(|f| f.exists()));
    let _ = std::fs::remove_dir_all(sim.files[0].parent().unwrap());
}

#[test]
fn the_papers_zero_initialization_hits_the_singularity() {
    let mut opts = options("unicycle", Mode::Clear, 1.0, 40);
    opts.plan.config.observer_init = ObserverInit::Zero;
    opts.out = out("zero-init");
    // The plan's dry run runs the same loop, so the singularity is reported
    // before anything is encrypted or written.
    match simulate("unicycle", &opts) {
        Err(LoopError::Singular {
            t, reason, mode, ..
        }) => {
            assert_eq!(mode, "bound");
            assert!((0.05..0.12).contains(&t), "hit at t = {t}");
            assert!(reason.contains("v = 0"), "{reason}");
        }
        other => panic!("expected the singularity, got {other:?}"),
    }
    assert!(!opts.out.join("trajectory.csv").exists());
}

#[test]
fn coarse_parameters_certify_a_larger_radius_that_still_holds() {
    let fine = simulate(
        "double-integrator",
        &unflooded(options("double-integrator", Mode::Encrypted, 3.0, 40)),
    )
    .unwrap();
    let coarse = simulate(
        "double-integrator",
        &unflooded(options("double-integrator", Mode::Encrypted, 3.0, 26)),
    )
    .unwrap();
    let (r_fine, r_coarse) = (certified_radius(&fine), certified_radius(&coarse));
    assert!(r_coarse > 100.0 * r_fine, "{r_coarse:e} vs {r_fine:e}");
    for sim in [&fine, &coarse] {
        let deviation = brunovsky_deviation(&DoubleIntegrator::default(), &sim.recording);
        let radius = certified_radius(sim);
        assert!(deviation <= radius, "{deviation:e} vs radius {radius:e}");
        let _ = std::fs::remove_dir_all(sim.files[0].parent().unwrap());
    }
    assert!(
        coarse.report.max_abs_encrypted_minus_clear["px"]
            > fine.report.max_abs_encrypted_minus_clear["px"]
    );
}

/// The default: every reply flooded (30 bits, 2^14 decryptions per key) at
/// the default scale, within 1e-4 of the clear run (3 s here; the 15 s
/// figure is in docs/security.md), and inside the certified radius, whose
/// δ charges the flooding.
#[test]
fn flooded_decryptions_keep_the_loop_within_its_precision_budget() {
    let log_scale = flatcrypt::ckks::DEFAULT_LOG_SCALE;
    let sim = simulate(
        "unicycle",
        &options("unicycle", Mode::Encrypted, 3.0, log_scale),
    )
    .unwrap();
    let r = &sim.report;
    let d = r.decryption.unwrap();
    assert!(
        d.flooded && d.stat_bits >= 30 && d.budget >= 1 << 14,
        "{d:?}"
    );
    // One reply per sample in the default (regions) layout.
    assert_eq!((d.decryptions, d.rekeys), (r.steps as u64, 0));
    for (state, e) in &r.max_abs_encrypted_minus_clear {
        assert!(*e < 1e-4, "|encrypted − clear| on {state} = {e:e}");
    }
    let deviation = brunovsky_deviation(&Unicycle::default(), &sim.recording);
    let radius = certified_radius(&sim);
    assert!(deviation <= radius, "{deviation:e} vs radius {radius:e}");
    let _ = std::fs::remove_dir_all(sim.files[0].parent().unwrap());
}
