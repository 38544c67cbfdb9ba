//! A spent decryption budget renews the keys mid-run: the plant installs
//! fresh keys, the gains are encrypted again (in process) or the cloud gets
//! a new setup (over a link), and the loop goes on as if nothing happened.

use flatcrypt::ckks::Flooding;
use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::run::{run, run_over};
use flatcrypt::closed_loop::session::{Framed, Remote, serve};
use flatcrypt::closed_loop::transport::InProcess;
use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::{Clear, Decryption};

/// 20 samples of 3 decryptions each under keys that serve 25.
fn plan(system: &Unicycle) -> Plan {
    let opts = PlanOptions {
        config: LoopConfig {
            horizon: 0.2,
            decryption: Decryption::Flooded(Flooding {
                budget: 8,
                ..Flooding::default()
            }),
            ..LoopConfig::default()
        },
        ..PlanOptions::default()
    };
    Plan::new(system, &opts).unwrap()
}

fn recording(system: &Unicycle) -> Recording {
    let info = system.info();
    Recording::new(
        info.states.iter().copied(),
        info.states.iter().map(|s| format!("{s}_ref")),
        info.inputs.iter().copied(),
    )
    .unwrap()
}

fn worst(rec: &Recording, a: &str, b: &str) -> f64 {
    rec.mode_rows(a)
        .zip(rec.mode_rows(b))
        .flat_map(|(x, y)| {
            x.state
                .iter()
                .zip(&y.state)
                .map(|(p, q)| (p - q).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

#[test]
fn keys_are_renewed_in_process_and_over_a_link() {
    let system = Unicycle::default();
    let plan = plan(&system);
    let quiet = Progress::new(0, "", true);
    let mut rec = recording(&system);
    run(
        &system,
        &plan,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &quiet,
        |_| (),
    )
    .unwrap();

    let mut local = plan.plant(Some([4; 32])).unwrap();
    run(
        &system,
        &plan,
        &mut local,
        "local",
        &mut rec,
        &quiet,
        |_| (),
    )
    .unwrap();
    let d = local.decryption_report();
    assert_eq!(d.decryptions, 20, "one reply per sample");
    assert_eq!(d.rekeys, 2, "20 decryptions under keys of 8 each");

    let (plant_end, cloud_end) = InProcess::pair(1 << 28);
    let cloud = std::thread::spawn(move || serve(cloud_end, |line| panic!("refused: {line}")));
    let mut plant = plan.plant(Some([4; 32])).unwrap();
    let mut remote = Remote::open(&system, &plan, &mut plant, Framed(plant_end), |_| {}).unwrap();
    run_over(&system, &plan, &mut remote, "remote", &mut rec, &quiet).unwrap();
    remote.close().unwrap();
    let summary = cloud.join().unwrap();
    assert_eq!(
        (summary.samples, summary.rekeys, summary.refused),
        (20, 2, 0)
    );
    assert_eq!(plant.decryption_report().rekeys, 2);

    // The same keys and randomness on both paths: the same numbers; and
    // both within the flooded precision budget of the clear loop.
    let rows = |m: &str| {
        rec.mode_rows(m)
            .map(|r| r.state.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(rows("local"), rows("remote"));
    assert!(worst(&rec, "local", "clear") <= plan.prediction.error.max(1e-4));
}
