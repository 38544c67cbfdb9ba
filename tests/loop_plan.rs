//! A plan is computed once and its public part is what a cloud may know.

use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions, PublicPlan};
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
    assert_eq!(plan.depth, 2, "Euler with encrypted gains and Ψ's product");
    assert_eq!(plan.params.q().len(), 1 + plan.depth);
    assert_eq!(plan.lanes, 4, "two chains tiled for two cloud outputs");
    assert_eq!(plan.steps(), 20);
    assert!(plan.prediction.error > 0.0 && plan.prediction.error < 1e-5);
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
