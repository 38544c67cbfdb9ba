//! Fleets: a few robots in the lanes of the same ciphertexts, each robot's
//! encrypted loop against its clear one, the robot column, the fleet report
//! and a robot that stops on its own.

use flatcrypt::closed_loop::output::record::Selection;
use flatcrypt::closed_loop::{
    Fleet, LoopConfig, Mode, PlanOptions, SimulateOptions, simulate_builtin,
};

fn out(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("flatcrypt-fleet-{}-{name}", std::process::id()))
}

fn options(out: &std::path::Path, mode: Mode, horizon: f64, fleet: Fleet) -> SimulateOptions {
    SimulateOptions {
        mode,
        plan: PlanOptions {
            config: LoopConfig {
                horizon,
                ..LoopConfig::default()
            },
            fleet,
            ..PlanOptions::default()
        },
        quiet: true,
        seed: Some([7; 32]),
        ..SimulateOptions::new(out)
    }
}

#[test]
fn every_robot_tracks_its_clear_loop_within_the_certified_radius() {
    let dir = out("tracks");
    let sim = simulate_builtin(
        "unicycle",
        &options(&dir, Mode::Encrypted, 0.1, Fleet::new(3, 11)),
    )
    .unwrap();
    let fleet = sim.report.fleet.as_ref().expect("a fleet report");
    assert_eq!(
        (
            fleet.robots,
            fleet.robots_per_ciphertext,
            fleet.ciphertext_sets
        ),
        (3, 3, 1)
    );
    assert!(fleet.stopped.is_empty(), "{:?}", fleet.stopped);
    assert!(fleet.bytes_per_robot_per_step.unwrap() > 0.0);

    // Each robot against its own clear loop, within the certificate's state
    // radius (derived from the dry run's δ), and not trivially equal.
    let radius = sim.report.certificate.as_ref().unwrap()["radius_state"]
        .as_f64()
        .unwrap();
    let trace = sim.recording.trace().unwrap();
    let n = sim.recording.state_names().len();
    let mut largest = 0.0f64;
    for robot in 0..3 {
        let enc = &trace.robots[&("encrypted".to_string(), robot)].states;
        let clear = &trace.robots[&("clear".to_string(), robot)].states;
        assert_eq!(enc.len(), clear.len());
        assert_eq!(enc.len(), n * 10, "robot {robot}: every sample traced");
        for (a, b) in enc.chunks(n).zip(clear.chunks(n)) {
            let d = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d <= radius, "robot {robot}: {d} > {radius}");
            largest = largest.max(d);
        }
    }
    assert!(
        largest > 0.0,
        "the encrypted loops equal the clear ones exactly"
    );
    let max = fleet.max_abs_encrypted_minus_clear.unwrap();
    assert!(max > 0.0 && max <= radius);

    // Different robots, different references.
    let starts: Vec<&[f64]> = (0..3)
        .map(|r| &trace.robots[&("clear".to_string(), r)].states[..n])
        .collect();
    assert!(starts[0] != starts[1] && starts[1] != starts[2]);

    // The robot column.
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("mode,robot,t,x,"));
    let robots: std::collections::BTreeSet<&str> =
        lines.map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(robots.into_iter().collect::<Vec<_>>(), ["0", "1", "2"]);

    // The report's fleet keys.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    for key in [
        "robots",
        "robots_per_ciphertext",
        "ciphertext_sets",
        "tracking_error",
        "max_abs_encrypted_minus_clear",
        "bytes_per_robot_per_step",
    ] {
        assert!(json["fleet"].get(key).is_some(), "fleet.{key}");
    }
    for key in ["p50", "p99", "max"] {
        assert!(json["fleet"]["tracking_error"][key].is_number(), "{key}");
    }
}

#[test]
fn a_singular_robot_is_reported_by_index_and_the_others_go_on() {
    // Robot 0 starts its observer at ẑ = 0 (the paper's choice): its v
    // crosses 0 at t ≈ 0.08 s. The others start from their measurement.
    let dir = out("singular");
    let mut opts = options(
        &dir,
        Mode::Clear,
        0.15,
        Fleet {
            record: Selection::Robots(vec![0, 2]),
            ..Fleet::new(3, 11)
        },
    );
    opts.plan.config.initial_estimate = Some(vec![0.0; 4]);
    let sim = simulate_builtin("unicycle", &opts).unwrap();
    let fleet = sim.report.fleet.unwrap();
    assert_eq!(fleet.stopped.len(), 1, "{:?}", fleet.stopped);
    let stopped = &fleet.stopped[0];
    assert_eq!((stopped.robot, stopped.mode.as_str()), (0, "clear"));
    assert!(stopped.t > 0.0 && stopped.t < 0.15, "{}", stopped.t);
    assert!(stopped.reason.contains("crossed 0"), "{}", stopped.reason);
    let trace = sim.recording.trace().unwrap();
    let n = sim.recording.state_names().len();
    assert!(trace.robots[&("clear".to_string(), 0)].states.len() < 15 * n);
    for robot in [1, 2] {
        assert_eq!(
            trace.robots[&("clear".to_string(), robot)].states.len(),
            15 * n
        );
    }
    // Only the selected robots have rows.
    let rows: std::collections::BTreeSet<usize> =
        sim.recording.rows().iter().map(|r| r.robot).collect();
    assert_eq!(rows.into_iter().collect::<Vec<_>>(), [0, 2]);
}

#[test]
fn robots_are_dealt_evenly_into_as_few_sets_as_fit() {
    let sets = |robots, capacity| Fleet::new(robots, 0).sets(capacity);
    assert_eq!(sets(8192, 4096), [0..4096, 4096..8192]);
    assert_eq!(sets(5000, 4096), [0..2500, 2500..5000]);
    assert_eq!(sets(2048, 4096), vec![(0..2048)]);
    assert_eq!(sets(1, 4096), vec![(0..1)]);
    // Robot r's reference does not depend on the fleet's size.
    assert_eq!(
        Fleet::new(3, 5).variation(2),
        Fleet::new(3000, 5).variation(2)
    );
    assert_eq!(Fleet::new(3, 5).variation(0), None);
}

#[test]
fn a_recorded_robot_outside_the_fleet_is_refused() {
    let dir = out("refused");
    let opts = options(
        &dir,
        Mode::Clear,
        0.05,
        Fleet {
            record: Selection::Robots(vec![1, 9]),
            ..Fleet::new(3, 0)
        },
    );
    let err = simulate_builtin("unicycle", &opts).unwrap_err();
    assert!(err.to_string().contains("robot 9"), "{err}");
}
