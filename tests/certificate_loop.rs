//! The certificate against the loop that runs. The real sampled loop —
//! nonlinear plant on the adaptive solver the runs use, features from the
//! estimate, the cloud's polynomial, `plant_input`, the observer step — is
//! linearized here along the reference, independently of the library's probe
//! (which uses a fixed-step flow), and driven by the certificate's own noise
//! bounds. Its worst case (the series `max_k Σ_i Σ_c ‖Φ(k, i+1) E_c,i‖ b_c`
//! of the time-varying linearization) must stay within the certified radius
//! of the loop that runs (`radius_loop`). For the unicycle and the car it
//! exceeds the flat-input model's radius (`radius_sampled`): a certificate
//! without the input-map term fails this test.

use flatcrypt::closed_loop::certify::{certificate, probe_error_matrix};
use flatcrypt::closed_loop::linearize::loop_mismatch;
use flatcrypt::closed_loop::plant::Plant;
use flatcrypt::closed_loop::{LoopConfig, Plan, PlanOptions};
use flatcrypt::control::certificate::SampledNoise;
use flatcrypt::flat::systems::{DoubleIntegrator, KinematicCar, Unicycle};
use flatcrypt::flat::{FlatSystem, brunovsky_state};
use nalgebra::{DMatrix, DVector};

/// Long enough for the slowest closed-loop pole (−1) to build the worst
/// case up (e^{−8} of it left), short enough for a test.
const HORIZON: f64 = 8.0;
/// Central-difference step: the adaptive solver's error (rtol 1e-10) over
/// h stays ~1e-6, the curvature term ~h² far below.
const H: f64 = 1e-4;

/// e⁺ of the real loop at sample time `t` from e and the noises
/// (η_v, η_z, η_y), around the reference.
fn real_step<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
    t: f64,
    e: &[f64],
    noise: (&[f64], &[f64], &[f64]),
) -> DVector<f64> {
    let info = system.info();
    let chains = info.chains().unwrap();
    let n = chains.dim();
    let now = plan.config.reference.sample(t, &chains).unwrap();
    let next = plan
        .config
        .reference
        .sample(t + plan.config.period, &chains)
        .unwrap();
    let z: Vec<f64> = (0..n).map(|i| now.z_ref[i] + e[i]).collect();
    let z_hat: Vec<f64> = (0..n).map(|i| z[i] - e[n + i]).collect();
    let x = system.state(&z).unwrap();
    let y: Vec<f64> = system
        .flat_outputs(&x)
        .unwrap()
        .iter()
        .zip(noise.2)
        .map(|(a, b)| a + b)
        .collect();
    let mut x_hat = system.state_unchecked(&z_hat).unwrap();
    for name in info.extension {
        let i = info.states.iter().position(|s| s == name).unwrap();
        x_hat[i] = x[i];
    }
    let features = system.state_features(&x_hat).unwrap();
    let v_ref: Vec<f64> = now.v_ref.iter().zip(noise.0).map(|(a, b)| a + b).collect();
    let cloud = plan
        .step_gains
        .sample(&z_hat, &y, &now.z_ref, &v_ref)
        .unwrap();
    let u = system
        .plant_input(&system.cloud_input(&features, &cloud.v).unwrap())
        .unwrap();
    let mut plant = Plant::new(system, x);
    plant.advance(&u, t, t + plan.config.period).unwrap();
    let z_next = brunovsky_state(system, plant.state(), &u).unwrap();
    let mut e_next: Vec<f64> = (0..n).map(|i| z_next[i] - next.z_ref[i]).collect();
    e_next.extend((0..n).map(|i| z_next[i] - cloud.z_hat[i] - noise.1[i]));
    DVector::from_vec(e_next)
}

/// The Jacobians of the real step at sample time `t`: A_k and the gains of
/// the v, ẑ⁺ and y noise.
fn linearize<Sys: FlatSystem>(system: &Sys, plan: &Plan, t: f64) -> [DMatrix<f64>; 4] {
    let chains = system.info().chains().unwrap();
    let (n, p) = (chains.dim(), chains.count());
    let sizes = [2 * n, p, n, p];
    let mut out = sizes.map(|c| DMatrix::zeros(2 * n, c));
    for (block, &cols) in sizes.iter().enumerate() {
        for j in 0..cols {
            let at = |h: f64| {
                let mut args = sizes.map(|c| vec![0.0; c]);
                args[block][j] = h;
                real_step(system, plan, t, &args[0], (&args[1], &args[2], &args[3]))
            };
            out[block].set_column(j, &((at(H) - at(-H)) / (2.0 * H)));
        }
    }
    out
}

fn spectral(m: &DMatrix<f64>) -> f64 {
    m.singular_values().max()
}

struct Outcome {
    worst: f64,
    radius_loop: f64,
    radius_model: f64,
}

fn check<Sys: FlatSystem>(system: &Sys) -> Outcome {
    let plan = Plan::new(
        system,
        &PlanOptions {
            config: LoopConfig {
                horizon: HORIZON,
                ..LoopConfig::default()
            },
            ..PlanOptions::default()
        },
    )
    .unwrap();
    let cert = certificate(system, &plan).unwrap();
    let sampled = cert.sampled.as_ref().unwrap();
    let SampledNoise::Channels { v, z, y } = sampled.noise_bounds else {
        panic!("the loop's certificate bounds the channels separately")
    };
    let bounds = [v, z, y];
    let info = system.info();
    let n = info.chains().unwrap().dim();
    let a_d = probe_error_matrix(&plan.step_gains, info.orders, plan.config.period).unwrap();
    let a_d = DMatrix::from_fn(2 * n, 2 * n, |i, j| a_d[i][j]);
    let probed = loop_mismatch(system, &plan).unwrap();

    let steps = plan.steps();
    // Φ(k, i+1) E_c,i for every past sample i, advanced by A_k each step.
    let mut past: Vec<[DMatrix<f64>; 3]> = Vec::with_capacity(steps);
    let mut worst = 0.0f64;
    let mut probe_gap = 0.0f64;
    for k in 0..steps {
        let t = k as f64 * plan.config.period;
        let [a_k, e_v, e_z, e_y] = linearize(system, &plan, t);
        // The library's mismatch is this loop's departure from the model,
        // entering x and ε alike.
        let d = DMatrix::from_fn(n, 2 * n, |i, j| probed.state[k][i][j]);
        let mut stacked = DMatrix::zeros(2 * n, 2 * n);
        stacked.rows_mut(0, n).copy_from(&d);
        stacked.rows_mut(n, n).copy_from(&d);
        probe_gap = probe_gap.max((&a_k - &a_d - stacked).abs().max());
        for m in past.iter_mut() {
            for c in m.iter_mut() {
                *c = &a_k * &*c;
            }
        }
        past.push([e_v, e_z, e_y]);
        // e_{k+1} = Σ_{i≤k} Φ(k+1, i+1) E_i ω_i; its norm bound every 10
        // samples and at the end (the SVDs dominate the test's time).
        if k % 10 == 9 || k + 1 == steps {
            let r: f64 = past
                .iter()
                .map(|m| {
                    m.iter()
                        .zip(bounds)
                        .map(|(c, b)| spectral(c) * b)
                        .sum::<f64>()
                })
                .sum();
            worst = worst.max(r);
        }
    }
    // Finite differences on the adaptive solver against the library's
    // fixed-step flow: agreement to the differences' own error (~1e-6).
    assert!(
        probe_gap < 1e-5,
        "{}: the library's loop mismatch differs from this linearization by {probe_gap:e}",
        info.name
    );
    let radius_loop = cert.radius_loop.unwrap();
    let radius_model = cert.radius_sampled.unwrap();
    eprintln!(
        "{}: linearized loop worst case {worst:.4e}, certified for the loop {radius_loop:.4e}, flat-input model {radius_model:.4e}",
        info.name
    );
    assert!(
        worst <= radius_loop,
        "{}: the linearized loop reaches {worst:e}, beyond the certified {radius_loop:e}",
        info.name
    );
    Outcome {
        worst,
        radius_loop,
        radius_model,
    }
}

#[test]
fn the_certificate_covers_the_linearized_unicycle_loop_and_the_model_alone_does_not() {
    let o = check(&Unicycle::default());
    assert!(
        o.worst > o.radius_model,
        "the input map with the estimated heading should push the loop past the flat-input radius ({:e} vs {:e})",
        o.worst,
        o.radius_model
    );
    assert!(o.radius_loop > o.radius_model);
}

#[test]
fn the_certificate_covers_the_linearized_car_loop() {
    let o = check(&KinematicCar::default());
    assert!(o.worst > o.radius_model);
}

#[test]
fn without_an_estimate_in_the_input_map_the_loop_is_the_model() {
    // Ψ = v for the double integrator: no mismatch, the two radii agree
    // (to the finite differences' error relative to the radius).
    let o = check(&DoubleIntegrator::default());
    assert!((o.radius_loop - o.radius_model).abs() <= 1e-6 * o.radius_model);
    assert!(o.worst <= o.radius_model);
}
