//! Dormand–Prince 5(4) against closed-form solutions, and its failure modes.

use flatcrypt::closed_loop::ode::{OdeError, Tolerances, integrate};

#[test]
fn exponential_decay_matches_closed_form() {
    let tol = Tolerances::default();
    let mut x = vec![1.0, -2.0];
    let stats = integrate(
        |_, x, dx| {
            dx[0] = -x[0];
            dx[1] = -3.0 * x[1];
        },
        0.0,
        5.0,
        &mut x,
        &tol,
    )
    .unwrap();
    assert!((x[0] - (-5.0f64).exp()).abs() < 1e-9, "{x:?}");
    assert!((x[1] + 2.0 * (-15.0f64).exp()).abs() < 1e-9, "{x:?}");
    assert!(
        stats.accepted > 5 && stats.next_step.is_some_and(|h| h > 0.0),
        "{stats:?}"
    );
    // FSAL: 6 new evaluations per step plus the very first one.
    assert_eq!(stats.evaluations, 1 + 6 * (stats.accepted + stats.rejected));
}

#[test]
fn harmonic_oscillator_keeps_phase_and_energy() {
    let tol = Tolerances::default();
    let omega = 2.0;
    let mut x = vec![1.0, 0.0];
    let t1 = 10.0;
    integrate(
        |_, x, dx| {
            dx[0] = x[1];
            dx[1] = -omega * omega * x[0];
        },
        0.0,
        t1,
        &mut x,
        &tol,
    )
    .unwrap();
    assert!((x[0] - (omega * t1).cos()).abs() < 1e-9, "{x:?}");
    assert!((x[1] + omega * (omega * t1).sin()).abs() < 1e-9, "{x:?}");
    let energy = x[1] * x[1] + omega * omega * x[0] * x[0];
    // Relative energy drift (explicit RK is not symplectic; it drifts slowly).
    let drift = (energy - omega * omega).abs() / (omega * omega);
    assert!(drift < 1e-9, "{energy}");
}

#[test]
fn sampled_calls_with_carried_step_match_closed_form() {
    // Zero-order hold use: many short calls, the step size carried over.
    let f = |t: f64, x: &[f64], dx: &mut [f64]| dx[0] = t.cos() * x[0];
    let period = 0.05;
    let run = |carry: bool| {
        let mut tol = Tolerances::default();
        let mut x = vec![1.0];
        let mut evaluations = 0;
        for k in 0..100 {
            let t0 = k as f64 * period;
            let stats = integrate(f, t0, t0 + period, &mut x, &tol).unwrap();
            evaluations += stats.evaluations;
            if carry {
                tol.initial_step = stats.next_step.or(tol.initial_step);
            }
        }
        (x[0], evaluations)
    };
    let (carried, carried_evals) = run(true);
    let (fresh, fresh_evals) = run(false);
    // x(t) = exp(sin t)
    let exact = 5.0f64.sin().exp();
    assert!((carried - exact).abs() < 1e-9, "{carried}");
    assert!((fresh - exact).abs() < 1e-9, "{fresh}");
    assert!(
        carried_evals < fresh_evals,
        "{carried_evals} vs {fresh_evals}"
    );
}

#[test]
fn time_dependent_forcing_matches_closed_form() {
    // ẋ = -x + sin t, x(0) = 0: x = (sin t - cos t + e^{-t}) / 2.
    let mut x = vec![0.0];
    integrate(
        |t, x, dx| dx[0] = -x[0] + t.sin(),
        0.0,
        7.0,
        &mut x,
        &Tolerances::default(),
    )
    .unwrap();
    let exact = (7.0f64.sin() - 7.0f64.cos() + (-7.0f64).exp()) / 2.0;
    assert!((x[0] - exact).abs() < 1e-9);
}

#[test]
fn stiff_problem_exhausts_step_budget() {
    let tol = Tolerances {
        max_steps: 2_000,
        ..Tolerances::default()
    };
    let mut x = vec![0.0];
    let err = integrate(
        |t, x, dx| dx[0] = -1e6 * (x[0] - t.cos()),
        0.0,
        10.0,
        &mut x,
        &tol,
    )
    .unwrap_err();
    match err {
        OdeError::TooManySteps { max_steps, t, t1 } => {
            assert_eq!(max_steps, 2_000);
            assert!(t > 0.0 && t < t1);
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
    assert!(x[0].is_finite(), "state is the last accepted one");
}

#[test]
fn singularity_reports_non_finite_not_panic() {
    // ẋ = 1/(1 - t) blows up at t = 1 (log singularity, then NaN past it).
    let mut x = vec![0.0];
    let err = integrate(
        |t, _, dx| dx[0] = if t < 1.0 { 1.0 / (1.0 - t) } else { f64::NAN },
        0.0,
        2.0,
        &mut x,
        &Tolerances::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            OdeError::NonFinite { .. }
                | OdeError::StepTooSmall { .. }
                | OdeError::TooManySteps { .. }
        ),
        "{err:?}"
    );
    let t_stop = match err {
        OdeError::NonFinite { t, .. }
        | OdeError::StepTooSmall { t, .. }
        | OdeError::TooManySteps { t, .. } => t,
        _ => unreachable!(),
    };
    assert!(t_stop > 0.99 && t_stop <= 1.0, "{t_stop}");
    assert!(x[0].is_finite());
}

#[test]
fn nan_initial_state_and_bad_settings_are_errors() {
    let f = |_: f64, x: &[f64], dx: &mut [f64]| dx[0] = x[0];
    let mut x = vec![f64::NAN];
    assert!(matches!(
        integrate(f, 0.0, 1.0, &mut x, &Tolerances::default()),
        Err(OdeError::NonFinite { index: 0, .. })
    ));
    let mut x = vec![1.0];
    let nan_deriv = |_: f64, _: &[f64], dx: &mut [f64]| dx[0] = f64::NAN;
    assert!(matches!(
        integrate(nan_deriv, 0.0, 1.0, &mut x, &Tolerances::default()),
        Err(OdeError::NonFinite { .. })
    ));
    let bad = Tolerances {
        rtol: f64::NAN,
        ..Tolerances::default()
    };
    assert!(matches!(
        integrate(f, 0.0, 1.0, &mut x, &bad),
        Err(OdeError::InvalidTolerance { name: "rtol", .. })
    ));
    assert!(matches!(
        integrate(f, 1.0, 0.0, &mut x, &Tolerances::default()),
        Err(OdeError::InvalidInterval { .. })
    ));
    // An empty interval is a no-op.
    integrate(f, 1.0, 1.0, &mut x, &Tolerances::default()).unwrap();
    assert_eq!(x, vec![1.0]);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// ẋ = a x over [t0, t0 + T]: exactly x0 e^{aT}, for decaying and growing a.
    #[test]
    fn linear_scalar_matches_exponential(
        a in -5.0f64..2.0,
        x0 in -10.0f64..10.0,
        t0 in -3.0f64..3.0,
        span in 0.0f64..2.0,
    ) {
        let mut x = vec![x0];
        integrate(|_, x, dx| dx[0] = a * x[0], t0, t0 + span, &mut x, &Tolerances::default()).unwrap();
        let exact = x0 * (a * span).exp();
        proptest::prop_assert!((x[0] - exact).abs() <= 1e-9 * exact.abs().max(1.0), "{} vs {}", x[0], exact);
    }
}
