//! The design is the user's: poles given on the command line reach the
//! certificate's error matrix, and the same poles track the circle.

use flatcrypt::closed_loop::{
    Design, LoopConfig, Mode, PlanOptions, SimulateOptions, simulate_builtin,
};
use flatcrypt::control::{ChainPoles, real_poles};
use nalgebra::DMatrix;
use std::process::Command;

/// Sorted real parts of the eigenvalues of `a`.
fn eigenvalues(a: &[Vec<f64>]) -> Vec<f64> {
    let n = a.len();
    let m = DMatrix::from_fn(n, n, |i, j| a[i][j]);
    let mut ev: Vec<f64> = m.complex_eigenvalues().iter().map(|z| z.re).collect();
    ev.sort_by(f64::total_cmp);
    ev
}

#[test]
fn certify_places_the_poles_given_on_the_command_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_flatcrypt"))
        .args([
            "certify",
            "unicycle",
            "--controller-poles=-2,-5",
            "--observer-poles=-6,-8",
            "--horizon",
            "0.5",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cert: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let a_e: Vec<Vec<f64>> = serde_json::from_value(cert["a_e"].clone()).unwrap();
    let expected = [-8.0, -8.0, -6.0, -6.0, -5.0, -5.0, -2.0, -2.0];
    for (got, want) in eigenvalues(&a_e).iter().zip(expected) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

#[test]
fn a_bad_pole_list_is_a_usage_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_flatcrypt"))
        .args(["certify", "unicycle", "--controller-poles=-2,x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"x\" is not a finite real pole"));
}

#[test]
fn the_same_poles_track_the_circle_in_the_clear() {
    let poles = ChainPoles {
        feedback: real_poles(&[-2.0, -5.0]),
        observer: real_poles(&[-6.0, -8.0]),
    };
    let out = std::env::temp_dir().join(format!("flatcrypt-design-{}", std::process::id()));
    let opts = SimulateOptions {
        mode: Mode::Clear,
        plan: PlanOptions {
            config: LoopConfig::default(),
            design: Design::Poles(vec![poles]),
            ..PlanOptions::default()
        },
        quiet: true,
        ..SimulateOptions::new(&out)
    };
    let sim = simulate_builtin("unicycle", &opts).unwrap();
    let e = sim.report.final_tracking_error["clear"];
    assert!(e < 1e-2, "tracking error {e:e} at 15 s");
    // A clear-only run measures no latency and no traffic.
    assert!(sim.report.latency_ms.is_none() && sim.report.bytes_per_step.is_none());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_pole_list_of_the_wrong_length_is_refused_at_plan_time() {
    let opts = PlanOptions {
        design: Design::Poles(vec![ChainPoles {
            feedback: real_poles(&[-1.0]),
            observer: real_poles(&[-4.0, -6.0]),
        }]),
        ..PlanOptions::default()
    };
    let err =
        flatcrypt::closed_loop::Plan::new(&flatcrypt::flat::systems::Unicycle::default(), &opts)
            .unwrap_err();
    assert!(err.to_string().contains("pole"), "{err}");
}

#[test]
fn a_waypoint_reference_from_csv_drives_the_loop() {
    let dir = std::env::temp_dir().join(format!("flatcrypt-waypoints-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The paper's circle, sampled every 0.1 s from before the loop starts
    // (a waypoint reference is at rest outside its samples, and a unicycle
    // at rest has no heading).
    let mut csv = String::from("t,z1,z2\n");
    for k in -5..=40 {
        let t = 0.1 * k as f64;
        csv += &format!("{t},{},{}\n", (t / 2.0).cos() * 2.0, (t / 2.0).sin() * 2.0);
    }
    let file = dir.join("circle.csv");
    std::fs::write(&file, csv).unwrap();
    let run = |file: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_flatcrypt"))
            .args([
                "simulate",
                "unicycle",
                "--mode",
                "clear",
                "--horizon",
                "3",
                "--quiet",
            ])
            .arg("--reference-file")
            .arg(file)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap()
    };
    let ok = run(&file);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let rows = std::fs::read_to_string(dir.join("out/trajectory.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 300);
    // A malformed file is refused, naming the line.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "t,z1,z2\n0,1,2\n0.1,x,2\n").unwrap();
    let refused = run(&bad);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("line 3"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
