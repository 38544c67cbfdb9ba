//! Commands are checked before they are applied: outside the system's
//! input limits they are saturated and counted, not finite they are
//! replaced by the held input and counted.

use flatcrypt::closed_loop::command::CommandGuard;
use flatcrypt::closed_loop::output::progress::Progress;
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::run::run;
use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::Clear;

flatcrypt::flat_system! {
    /// A point mass whose actuators give at most 0.2 in each axis.
    pub struct Weak;
    name: "weak",
    states: [px, vx, py, vy],
    inputs: [ax, ay],
    flat_outputs: [x: 2, y: 2],
    flat_inputs: [v1, v2],
    dynamics: [vx, ax, vy, ay],
    flat_map: [px, py],
    state_map: [x[0], x[1], y[0], y[1]],
    input_map: [x[2], y[2]],
    features: [],
    cloud_input: [ax = v1, ay = v2],
    input_limits: [(-0.2, 0.2), (-0.2, 0.2)],
}

#[test]
fn the_guard_saturates_rejects_and_counts() {
    let mut g = CommandGuard::new(vec![(-1.0, 1.0), (0.0, 2.0)], 2);
    assert_eq!(g.admit(vec![0.5, 1.0]), vec![0.5, 1.0]);
    assert_eq!(g.admit(vec![3.0, -1.0]), vec![1.0, 0.0]);
    // Not finite: the last applied input, held.
    assert_eq!(g.admit(vec![f64::NAN, 1.0]), vec![1.0, 0.0]);
    assert_eq!(g.admit(vec![0.0, f64::INFINITY]), vec![1.0, 0.0]);
    assert_eq!((g.clipped, g.rejected), (1, 2));
}

#[test]
fn a_loop_never_applies_a_command_beyond_the_limits() {
    let system = Weak::default();
    let plan = Plan::new(
        &system,
        &PlanOptions {
            config: LoopConfig {
                horizon: 0.5,
                ..LoopConfig::default()
            },
            ..PlanOptions::default()
        },
    )
    .unwrap();
    let info = system.info();
    let mut rec = Recording::new(
        info.states.iter().copied(),
        info.states.iter().map(|s| format!("{s}_ref")),
        info.inputs.iter().copied(),
    )
    .unwrap();
    let quiet = Progress::new(0, "", true);
    let stats = run(
        &system,
        &plan,
        &mut Clear::default(),
        "clear",
        &mut rec,
        &quiet,
        |_| (),
    )
    .unwrap();
    assert!(
        stats.commands_clipped > 0,
        "the start 0.5 off the reference asks for more"
    );
    assert_eq!(stats.commands_rejected, 0);
    assert!(
        rec.mode_rows("clear")
            .all(|r| r.input.iter().all(|u| u.abs() <= 0.2))
    );
}

#[test]
fn the_unicycle_declares_limits_its_paper_run_stays_within() {
    let limits = Unicycle::default().input_limits();
    assert_eq!(limits, vec![(-20.0, 20.0), (-20.0, 20.0)]);
}
