//! A sample's traffic near the ciphertext floor: the default (regions)
//! layout sends one seeded ciphertext up and one trimmed ciphertext down,
//! the reference inside the one value, within the byte budgets of the
//! bandwidth issue (600 kB at N = 2^14, 300 kB at N = 2^13), and the
//! layout that sends one value per field sends several times more.

use flatcrypt::closed_loop::layout::Packing;
use flatcrypt::closed_loop::output::report::BytesPerStep;
use flatcrypt::closed_loop::params::ParamsChoice;
use flatcrypt::closed_loop::{
    CkksOptions, LoopConfig, Mode, PlanOptions, SimulateOptions, simulate_builtin,
};

fn bytes(system: &str, ring: ParamsChoice, packing: Packing) -> (BytesPerStep, u32) {
    let opts = SimulateOptions {
        mode: Mode::Encrypted,
        plan: PlanOptions {
            config: LoopConfig {
                horizon: 0.05,
                packing,
                ..LoopConfig::default()
            },
            ckks: CkksOptions {
                ring,
                ..CkksOptions::default()
            },
            ..PlanOptions::default()
        },
        out: std::env::temp_dir().join(format!(
            "flatcrypt-traffic-{}-{system}-{ring:?}-{packing:?}",
            std::process::id()
        )),
        quiet: true,
        seed: Some([9; 32]),
    };
    let sim = simulate_builtin(system, &opts).unwrap();
    let _ = std::fs::remove_dir_all(&opts.out);
    let r = sim.report;
    (r.bytes_per_step.unwrap(), r.params.log_n)
}

#[test]
fn a_unicycle_sample_is_one_ciphertext_each_way_within_the_budgets() {
    let (b, log_n) = bytes("unicycle", ParamsChoice::Seed, Packing::Regions);
    assert_eq!(log_n, 14);
    assert_eq!(
        b.by_kind.reference, 0,
        "the reference travels in the sample"
    );
    assert_eq!(b.up, b.by_kind.sample);
    assert_eq!(b.down, b.by_kind.reply);
    assert!(b.up + b.down <= 600_000, "{b:?}");
    // One seeded ciphertext: c0 alone, each residue in its prime's bit
    // length (60 + 60 bits for the [60, 60] chain the planner fits to the
    // dry run's values), plus its header and seed.
    assert!(b.up <= (1 << 14) * (60 + 60) / 8 + 64, "{b:?}");

    let (auto, log_n) = bytes("unicycle", ParamsChoice::Auto, Packing::Regions);
    assert_eq!(log_n, 13, "depth 1 fits the smaller ring at 128 bits");
    assert!(auto.up + auto.down <= 300_000, "{auto:?}");
}

#[test]
fn other_systems_send_several_times_less_than_one_value_per_field() {
    for system in ["double-integrator", "kinematic-car"] {
        let (one, _) = bytes(system, ParamsChoice::Seed, Packing::Regions);
        let (fields, _) = bytes(system, ParamsChoice::Seed, Packing::Lanes);
        assert!(
            5 * (one.up + one.down) <= fields.up + fields.down,
            "{system}: {one:?} vs {fields:?}"
        );
    }
}
