//! A plan is computed once and its public part is what a cloud may know.

use flatcrypt::closed_loop::layout::Layout;
use flatcrypt::closed_loop::{
    CkksOptions, FIT_MARGIN_BITS, LoopConfig, Plan, PlanOptions, PublicPlan,
};
use flatcrypt::flat::systems::Unicycle;

fn plan(encrypted_gains: bool) -> (Unicycle, Plan) {
    let system = Unicycle::default();
    let opts = PlanOptions {
        config: LoopConfig {
            horizon: 0.2,
            encrypted_gains,
            ..LoopConfig::default()
        },
        ..PlanOptions::default()
    };
    let plan = Plan::new(&system, &opts).unwrap();
    (system, plan)
}

#[test]
fn the_plan_holds_what_every_run_needs() {
    let (_, plan) = plan(true);
    assert_eq!(plan.depth, 1, "the sample's linear map is one product");
    assert!(plan.params.max_level() >= plan.depth);
    // Two chains of order 2, two cloud outputs: a group of 6 lanes (a
    // chain's inputs) per ẑ value and per chain's share of an output.
    assert_eq!(
        plan.layout,
        Layout::Regions {
            chains: 2,
            order: 2,
            blocks: 2
        }
    );
    assert_eq!(plan.layout.lanes(), (4 + 4) * 6);
    assert_eq!(plan.layout.reply_terms(), 2 * 6);
    assert_eq!(plan.steps(), 20);
    // Flooded decryption (the default) is charged to the bound: within
    // the 1e-4 precision budget, far above the unflooded error.
    assert!(plan.prediction.error > 1e-6 && plan.prediction.error < 1e-4);
    assert_eq!(plan.gains.chains[0].k, vec![3.0, 4.0]);
    assert_eq!(plan.gains.chains[0].l, vec![10.0, 24.0]);
}

#[test]
fn the_public_plan_rebuilds_the_parameters_and_hides_encrypted_gains() {
    let (system, plan) = plan(true);
    let public = plan.public(&system);
    assert!(public.clear_gains.is_none());
    assert_eq!(
        public.params().unwrap().fingerprint(),
        plan.params.fingerprint()
    );
    // It survives the wire as JSON, fingerprint and all.
    let back: PublicPlan = serde_json::from_str(&serde_json::to_string(&public).unwrap()).unwrap();
    assert_eq!(back.fingerprint(), public.fingerprint());
    // Any change of what the cloud computes changes the fingerprint.
    let mut other = public.clone();
    other.period *= 2.0;
    assert_ne!(other.fingerprint(), public.fingerprint());
    // A public plan naming other primes than its fingerprint is refused.
    let mut lying = public.clone();
    lying.params_fingerprint ^= 1;
    assert!(lying.params().is_err());
}

#[test]
fn clear_gains_are_part_of_the_public_plan() {
    let (system, plan) = plan(false);
    let gains = plan.public(&system).clear_gains.unwrap();
    assert_eq!(gains.per_chain.len(), 2);
    assert_eq!(gains.per_chain[0][0], vec![3.0, 4.0]);
    assert_eq!(plan.depth, 1, "integer K costs no level with clear gains");
}

#[test]
fn bad_timing_is_refused_before_anything_runs() {
    let system = Unicycle::default();
    for (horizon, period) in [
        (0.0, 0.01),
        (1.0, -0.01),
        (f64::NAN, 0.01),
        (1.0, f64::INFINITY),
    ] {
        let opts = PlanOptions {
            config: LoopConfig {
                horizon,
                period,
                ..LoopConfig::default()
            },
            ..PlanOptions::default()
        };
        let err = Plan::new(&system, &opts).unwrap_err();
        assert!(err.to_string().contains("positive and finite"), "{err}");
    }
}

/// The force/torque unicycle of `examples/custom_system.rs`, with the
/// heading estimated instead of held: the order-3 trap (θ̂ = atan2(0, 0)
/// one sample in).
mod trap {
    flatcrypt::flat_system! {
        /// ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω, v̇ = F, ω̇ = τ, Ḟ = j.
        pub struct Trapped;
        name: "trapped",
        states: [x, y, theta, v, omega, f],
        extension: [v, omega, f],
        inputs: [j, tau],
        flat_outputs: [z1: 3, z2: 3],
        flat_inputs: [v1, v2],
        dynamics: [v * theta.cos(), v * theta.sin(), omega, f, tau, j],
        flat_map: [x, y],
        state_map: {
            let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
            let speed = speed2.sqrt();
            [z1[0], z2[0], z2[1].atan2(z1[1]), speed,
             (z1[1] * z2[2] - z2[1] * z1[2]) / speed2, (z1[1] * z1[2] + z2[1] * z2[2]) / speed]
        },
        input_map: {
            let speed2 = z1[1] * z1[1] + z2[1] * z2[1];
            let speed = speed2.sqrt();
            let (c, s) = (z1[1] / speed, z2[1] / speed);
            let omega = (z1[1] * z2[2] - z2[1] * z1[2]) / speed2;
            let force = (z1[1] * z1[2] + z2[1] * z2[2]) / speed;
            [c * z1[3] + s * z2[3] + speed * omega * omega,
             (c * z2[3] - s * z1[3] - 2.0 * force * omega) / speed]
        },
        features: [
            cos_theta = theta.cos(), sin_theta = theta.sin(), v_omega2 = v * omega * omega,
            cos_theta_v = theta.cos() / v, sin_theta_v = theta.sin() / v,
            two_f_omega_v = 2.0 * f * omega / v,
        ],
        cloud_input: [
            j = cos_theta * v1 + sin_theta * v2 + v_omega2,
            tau = cos_theta_v * v2 - sin_theta_v * v1 - two_f_omega_v,
        ],
    }
}

#[test]
fn features_ill_conditioned_at_the_first_estimates_are_refused_at_plan_time() {
    let opts = PlanOptions {
        config: LoopConfig {
            horizon: 1.0,
            initial_state: Some(vec![1.5, 0.0, std::f64::consts::FRAC_PI_2, 1.0, 1.0, 0.0]),
            ..LoopConfig::default()
        },
        ..PlanOptions::default()
    };
    let err = Plan::new(&trap::Trapped::default(), &opts).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("theta"), "{text}");
    assert!(
        text.contains("extension"),
        "the message suggests the rule: {text}"
    );
}

#[test]
fn the_initial_state_and_the_observer_start_are_the_users_or_the_systems() {
    use flatcrypt::closed_loop::run::initial_state;
    use flatcrypt::flat::FlatSystem;
    let system = Unicycle::default();
    let paper = vec![0.5, 3.5, std::f64::consts::FRAC_PI_6, 1.0];
    assert_eq!(system.default_initial_state(), Some(paper.clone()));
    assert_eq!(
        initial_state(&system, &LoopConfig::default()).unwrap(),
        paper
    );
    let mine = LoopConfig {
        initial_state: Some(vec![0.0, 0.0, 0.0, 2.0]),
        ..LoopConfig::default()
    };
    assert_eq!(
        initial_state(&system, &mine).unwrap(),
        vec![0.0, 0.0, 0.0, 2.0]
    );
    // Lengths are checked, before anything runs.
    let short = LoopConfig {
        initial_state: Some(vec![1.0]),
        ..LoopConfig::default()
    };
    assert!(initial_state(&system, &short).is_err());
    let opts = |z: Vec<f64>| PlanOptions {
        config: LoopConfig {
            horizon: 0.1,
            initial_estimate: Some(z),
            ..LoopConfig::default()
        },
        ..PlanOptions::default()
    };
    assert!(Plan::new(&system, &opts(vec![0.0; 3])).is_err());
    assert!(Plan::new(&system, &opts(vec![0.5, 1.0, 3.5, 0.5])).is_ok());
}

/// A loop that never rescales runs on the capacity chain its dry run's
/// values need: the unicycle's reply terms stay below 2^4, so at Δ = 2^56
/// two 60-bit primes hold Δ² times them with FIT_MARGIN_BITS to spare (the
/// generic chain for |value| < 2^4 plus the encoder's headroom takes three).
/// At Δ = 2^57 the fitted chain would take three primes as well, and the
/// plan keeps the generic one.
#[test]
fn a_capacity_chain_is_fitted_to_the_values_the_dry_run_bounds() {
    let system = Unicycle::default();
    let with_scale = |log_scale| {
        let opts = PlanOptions {
            config: LoopConfig {
                horizon: 0.5,
                ..LoopConfig::default()
            },
            ckks: CkksOptions {
                log_scale,
                ..CkksOptions::default()
            },
            ..PlanOptions::default()
        };
        Plan::new(&system, &opts).unwrap()
    };
    let plan = with_scale(56);
    assert!(!plan.prediction.rescales);
    let bits: Vec<u32> = plan
        .params
        .q()
        .iter()
        .map(|q| 64 - q.leading_zeros())
        .collect();
    assert_eq!(bits, [60, 60]);
    let capacity = plan.params.log_q_at(plan.params.max_level()) - 1.0;
    let margin = capacity - 2.0 * 56.0 - plan.prediction.magnitude.log2();
    assert!(margin >= FIT_MARGIN_BITS, "{margin}");
    assert!(
        plan.prediction.magnitude > 8.0,
        "the margin is not the generic one"
    );

    // 2·57 + 4 + 4 + 1 = 123 bits in [20, 43, 60].
    let generic = with_scale(57);
    assert_eq!(generic.params.q().len(), 3);
    let q = generic.params.log_q_at(generic.params.max_level());
    assert!((q - 123.0).abs() < 1.0, "{q}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The cloud recomputes the fingerprint from the JSON it received, so
    /// every f64 of the public plan must parse back to the same bits.
    #[test]
    fn the_fingerprint_survives_the_wire(bits in 1.0f64..200.0, period in 1e-4f64..1.0) {
        let system = Unicycle::default();
        let plan = Plan::new(&system, &PlanOptions::default()).unwrap();
        let mut public = plan.public(&system);
        public.downlink_bits = Some(bits);
        public.period = period;
        let back: PublicPlan = serde_json::from_slice(&serde_json::to_vec(&public).unwrap()).unwrap();
        proptest::prop_assert_eq!(back.fingerprint(), public.fingerprint());
    }
}
