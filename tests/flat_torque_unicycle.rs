//! A system that is not built in, written with ordinary math (`2.0 * x`,
//! `1.0 / v`, a parameter on the left, `powi`, `sqrt`, `atan2`): a unicycle
//! driven by force and torque (6 states, flat outputs of order 3 + 3). It
//! passes its self-check, a wrong Φ fails naming the equation, and the
//! order-3 trap — features from θ̂ = atan2(ż₂, ż₁) while the measured
//! observer start keeps ż at exactly 0 — is reported before any run, naming
//! the feature and the state; listing θ under `extension` removes it.

use flatcrypt::flat::check::{self, Equation, conditioning, verify, verify_with};
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::flat::{FlatError, FlatSystem};

macro_rules! torque_unicycle {
    ($ident:ident, $name:literal, [$($ext:ident),*]) => {
        flatcrypt::flat_system! {
            /// ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω, v̇ = a, ω̇ = τ / I, ȧ = j.
            pub struct $ident {
                /// Moment of inertia I.
                inertia: f64 = 2.0,
                /// Scales ω in Φ: 1 is right, anything else a wrong Φ.
                omega_scale: f64 = 1.0,
            }
            name: $name,
            states: [x, y, theta, v, omega, a],
            extension: [$($ext),*],
            inputs: [jerk, tau],
            flat_outputs: [z1: 3, z2: 3],
            flat_inputs: [v1, v2],
            dynamics: [v * theta.cos(), v * theta.sin(), omega, a, tau / inertia, jerk],
            flat_map: [x, y],
            state_map: {
                let speed = (z1[1].powi(2) + z2[1].powi(2)).sqrt();
                [
                    z1[0],
                    z2[0],
                    z2[1].atan2(z1[1]),
                    speed,
                    omega_scale * (z1[1] * z2[2] - z2[1] * z1[2]) / speed.powi(2),
                    (z1[1] * z1[2] + z2[1] * z2[2]) * (1.0 / speed),
                ]
            },
            input_map: {
                let speed = (z1[1].powi(2) + z2[1].powi(2)).sqrt();
                let c = z1[1] / speed;
                let s = z2[1] / speed;
                let omega = (z1[1] * z2[2] - z2[1] * z1[2]) / speed.powi(2);
                let a = c * z1[2] + s * z2[2];
                [
                    c * z1[3] + s * z2[3] + speed * omega.powi(2),
                    inertia * (c * z2[3] - s * z1[3] - 2.0 * a * omega) / speed,
                ]
            },
            features: [
                cos_theta = theta.cos(),
                sin_theta = theta.sin(),
                centripetal = v * omega * omega,
                cos_theta_v = theta.cos() / v,
                sin_theta_v = theta.sin() / v,
                coriolis = 2.0 * a * omega / v,
            ],
            cloud_input: [
                jerk = cos_theta * v1 + sin_theta * v2 + centripetal,
                tau = inertia * (cos_theta_v * v2 - sin_theta_v * v1 - coriolis),
            ],
            singular: [
                z1[1] * z1[1] + z2[1] * z2[1] < 1e-12 => "speed v = 0: heading undefined",
            ],
        }
    };
}

torque_unicycle!(Trap, "torque-unicycle-trap", [v, omega, a]);
torque_unicycle!(Held, "torque-unicycle", [v, theta, omega, a]);

#[test]
fn ordinary_math_passes_the_self_check() {
    let report = verify(&Held::default()).expect("flat");
    assert!(report.worst() <= 1e-10, "{report:?}");
    assert!(Trap::default().self_check(16, 3).unwrap().worst() <= 1e-10);
}

#[test]
fn a_wrong_phi_fails_naming_the_equation() {
    let wrong = Held {
        omega_scale: 1.5,
        ..Held::default()
    };
    match verify(&wrong) {
        Err(FlatError::SelfCheckFailed {
            equation, residual, ..
        }) => {
            // The wrong ω breaks θ̇ = ω and ω̇ = τ/I (rows 2 and 4).
            assert!(
                matches!(
                    equation,
                    Equation::Dynamics {
                        row: 2 | 4,
                        state: "theta" | "omega"
                    }
                ),
                "{equation:?}"
            );
            assert!(residual > 1e-3, "{residual}");
        }
        other => panic!("expected a failed self-check, got {other:?}"),
    }
    let message = verify(&wrong).unwrap_err().to_string();
    assert!(
        message.contains("dynamics row") && message.contains("omega"),
        "{message}"
    );
    // A loose enough tolerance accepts it: the check measures, it does not guess.
    assert!(verify_with(&wrong, 8, 1, 1e3).is_ok());
}

/// The estimate after one Euler sample from the measured start
/// ẑ(0) = (y(0), 0, …): only the top derivative of each chain has moved.
fn after_one_sample(y0: &[f64], orders: &[usize], top: &[f64]) -> Vec<f64> {
    let mut z = Vec::new();
    for ((&y, &g), &t) in y0.iter().zip(orders).zip(top) {
        z.push(y);
        z.extend(std::iter::repeat_n(0.0, g - 2));
        z.push(t);
    }
    z
}

#[test]
fn the_order_three_trap_is_reported_before_the_run() {
    let trap = Trap::default();
    let z = after_one_sample(&[0.0, -1.0], &[3, 3], &[0.03, 0.01]);
    // The plant's own v, ω, a at rest-ish start.
    let err = conditioning(&trap, &z, &[0.5, 0.0, 0.0], 1e6).unwrap_err();
    match &err {
        FlatError::IllConditioned {
            feature,
            state,
            estimate,
            ..
        } => {
            assert_eq!(*state, "theta", "{err}");
            assert!(feature.contains("theta"), "{err}");
            assert!(
                estimate.as_deref().is_some_and(|e| e.ends_with('\'')),
                "{err}"
            );
        }
        other => panic!("expected IllConditioned, got {other:?}"),
    }
    assert!(
        err.to_string().contains("extension"),
        "the error suggests the rule: {err}"
    );

    // Holding θ in the plant removes the trap.
    let held = Held::default();
    let ok = conditioning(&held, &z, &[0.5, 0.0, 0.0, 0.0], 1e6).expect("well conditioned");
    assert!(ok.worst_gain <= 1e-12, "{ok:?}");
}

#[test]
fn a_division_by_a_zero_state_names_it() {
    // Only a is held, so v̂ = |ż| = 0 one sample in: the features divide by it.
    torque_unicycle!(OnlyA, "torque-unicycle-a", [a]);
    let z = after_one_sample(&[0.0, -1.0], &[3, 3], &[0.03, 0.01]);
    match conditioning(&OnlyA::default(), &z, &[0.0], 1e6) {
        Err(FlatError::IllConditioned {
            state,
            estimate: None,
            ..
        }) => assert!(["v", "omega"].contains(&state), "{state}"),
        other => panic!("expected a non-finite feature, got {other:?}"),
    }
}

#[test]
fn the_built_in_unicycle_is_well_conditioned_one_sample_in() {
    // Order 2: ż moves in the first sample, so θ̂ is defined.
    let sys = Unicycle::default();
    let z = after_one_sample(&[0.0, -1.0], sys.info().orders, &[0.03, 0.01]);
    let report = conditioning(&sys, &z, &[0.5], 1e6).expect("well conditioned");
    assert!(
        report.worst_gain.is_finite() && report.worst_gain > 0.0,
        "{report:?}"
    );
    assert_eq!(check::brunovsky_names(&sys), ["z1", "z1'", "z2", "z2'"]);
}

#[test]
fn a_wrong_phi_fails_at_plan_time() {
    use flatcrypt::closed_loop::{LoopError, Plan, PlanOptions};
    let wrong = Held {
        omega_scale: 1.5,
        ..Held::default()
    };
    match Plan::new(&wrong, &PlanOptions::default()) {
        Err(LoopError::Setup(FlatError::SelfCheckFailed { equation, .. })) => {
            assert!(
                matches!(equation, Equation::Dynamics { .. }),
                "{equation:?}"
            );
        }
        other => panic!("expected the self-check to fail the plan, got {other:?}"),
    }
}
