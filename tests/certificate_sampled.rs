//! Sampled certificate: A_d against an independent simulation of the
//! sampled loop, Schur stability, the T → 0 limit, and simulations that
//! must stay inside the certified radius.

use flatcrypt::control::certificate::{
    CertificateInput, Disturbance, Integrator, ReferenceBound, SampledInput, SampledNoise, certify,
    chain_system, convolution_radius, error_matrix, increment_matrix, sampled_error_system,
};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const K: [f64; 2] = [3.0, 4.0];
const L: [f64; 2] = [10.0, 24.0];

fn unicycle(sampled: Option<SampledInput>) -> CertificateInput {
    CertificateInput {
        orders: vec![2, 2],
        feedback_gains: vec![K.to_vec(), K.to_vec()],
        observer_gains: vec![L.to_vec(), L.to_vec()],
        disturbance: Disturbance::Direct { delta: 1e-9 },
        lambda: 0.5,
        initial_error: 1.0,
        sampled,
    }
}

fn sampled(period: f64, integrator: Integrator, noise: SampledNoise) -> SampledInput {
    SampledInput {
        period,
        integrator,
        noise,
        reference: None,
        a_d: None,
        mismatch: None,
        margin: 0.1,
    }
}

/// One explicit RK step of `x' = f(x)`, written independently of the library.
fn rk_step(
    x: &DVector<f64>,
    t: f64,
    scheme: &Integrator,
    f: &dyn Fn(&DVector<f64>) -> DVector<f64>,
) -> DVector<f64> {
    match scheme {
        Integrator::Euler => x + f(x) * t,
        Integrator::Heun => {
            let k1 = f(x);
            let k2 = f(&(x + &k1 * t));
            x + (k1 + k2) * (t / 2.0)
        }
        Integrator::Rk4 => {
            let k1 = f(x);
            let k2 = f(&(x + &k1 * (t / 2.0)));
            let k3 = f(&(x + &k2 * (t / 2.0)));
            let k4 = f(&(x + &k3 * t));
            x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (t / 6.0)
        }
        Integrator::Tableau { .. } => unreachable!("not used in these tests"),
    }
}

/// State of the sampled loop: true chains z (2 double integrators) and observer ẑ.
struct Loop {
    z: DVector<f64>,
    zh: DVector<f64>,
}

/// One sample of the loop the cloud runs: v from ẑ_k, plant exact under ZOH
/// (fine-step RK4 on the chains is exact for double integrators with v held),
/// observer one RK step with y(t_k), v_k held; noise added on v, ẑ⁺, y.
fn loop_step(
    s: &mut Loop,
    t: f64,
    scheme: &Integrator,
    zref: &DVector<f64>,
    vref: &DVector<f64>,
    noise: (&DVector<f64>, &DVector<f64>, &DVector<f64>),
) {
    let sys = chain_system(
        &[2, 2],
        &[K.to_vec(), K.to_vec()],
        &[L.to_vec(), L.to_vec()],
    )
    .unwrap();
    let v = vref - &sys.k * (&s.zh - zref) + noise.0;
    let y = &sys.c * &s.z + noise.2;
    let (a, b, c, l) = (sys.a.clone(), sys.b.clone(), sys.c.clone(), sys.l.clone());
    let plant = |x: &DVector<f64>| &a * x + &b * &v;
    s.z = rk_step(&s.z, t, &Integrator::Rk4, &plant);
    let obs = |x: &DVector<f64>| &a * x + &b * &v + &l * (&y - &c * x);
    s.zh = rk_step(&s.zh, t, scheme, &obs) + noise.1;
}

fn error(s: &Loop, zref: &DVector<f64>) -> DVector<f64> {
    let mut e = DVector::zeros(8);
    e.rows_mut(0, 4).copy_from(&(&s.z - zref));
    e.rows_mut(4, 4).copy_from(&(&s.z - &s.zh));
    e
}

#[test]
fn a_d_matches_a_probed_simulation_of_the_loop() {
    let sys = chain_system(
        &[2, 2],
        &[K.to_vec(), K.to_vec()],
        &[L.to_vec(), L.to_vec()],
    )
    .unwrap();
    let zero = DVector::zeros(4);
    let zero2 = DVector::zeros(2);
    for scheme in [Integrator::Euler, Integrator::Heun, Integrator::Rk4] {
        let t = 0.05;
        let built = sampled_error_system(&sys, t, &scheme).unwrap();
        // Probe e ↦ e⁺ with unit vectors (reference at rest): z = x, ẑ = x − ε.
        let mut probed = DMatrix::zeros(8, 8);
        for j in 0..8 {
            let mut e = DVector::zeros(8);
            e[j] = 1.0;
            let x = e.rows(0, 4).into_owned();
            let mut s = Loop {
                z: x.clone(),
                zh: &x - e.rows(4, 4),
            };
            loop_step(&mut s, t, &scheme, &zero, &zero2, (&zero2, &zero, &zero2));
            probed.set_column(j, &error(&s, &zero));
        }
        assert!(
            (&probed - &built.a_d).norm() < 1e-12,
            "{scheme:?}: {}",
            &probed - &built.a_d
        );
        // Reference gain: a constant reference offset z_ref with e = 0.
        let zr = DVector::from_vec(vec![0.3, -0.2, 0.5, 0.7]);
        let vr = DVector::from_vec(vec![0.4, -0.9]);
        let mut s = Loop {
            z: zr.clone(),
            zh: zr.clone(),
        };
        loop_step(&mut s, t, &scheme, &zr, &vr, (&zero2, &zero, &zero2));
        // x⁺ uses z_ref(t_{k+1}) = Φ z_ref + Γ v_ref (a reference exact under ZOH).
        let (phi, gamma) = flatcrypt::control::certificate::zoh_chains(&[2, 2], t);
        let zr_next = &phi * &zr + &gamma * &vr;
        let e_next = error(&s, &zr_next);
        let mut rv = DVector::zeros(6);
        rv.rows_mut(0, 4).copy_from(&zr);
        rv.rows_mut(4, 2).copy_from(&vr);
        assert!(
            (e_next - &built.gain_reference * rv).norm() < 1e-12,
            "{scheme:?}"
        );
    }
}

#[test]
fn generic_tableau_reproduces_rk4() {
    let f = DMatrix::from_row_slice(2, 2, &[-10.0, 1.0, -24.0, 0.0]);
    let rk4 = increment_matrix(&Integrator::Rk4, &f, 0.1).unwrap();
    let tf = &f * 0.1;
    let i = DMatrix::<f64>::identity(2, 2);
    let series = &i + &tf / 2.0 + &tf * &tf / 6.0 + &tf * &tf * &tf / 24.0;
    assert!((&rk4 - series).norm() < 1e-14);
    let bad = Integrator::Tableau {
        a: vec![vec![1.0]],
        b: vec![1.0],
    };
    assert!(increment_matrix(&bad, &f, 0.1).is_err());
}

#[test]
fn sampled_is_schur_stable_and_tends_to_continuous() {
    let delta_c = 1e-9;
    let sys = chain_system(
        &[2, 2],
        &[K.to_vec(), K.to_vec()],
        &[L.to_vec(), L.to_vec()],
    )
    .unwrap();
    let conv = convolution_radius(&error_matrix(&sys), delta_c).unwrap();
    let cont = certify(&unicycle(None)).unwrap();
    for scheme in [Integrator::Euler, Integrator::Rk4] {
        let mut series = Vec::new();
        let mut lyap_gaps = Vec::new();
        for t in [0.01, 0.003, 0.001] {
            // A continuous disturbance of size δ acts as ≈ Tδ per sample.
            let s = sampled(
                t,
                scheme.clone(),
                SampledNoise::Direct {
                    delta: t * delta_c,
                    gain: None,
                },
            );
            let c = certify(&unicycle(Some(s))).unwrap();
            let d = c.sampled.unwrap();
            // Slowest pole −1: ρ(A_d) ≈ 1 − T.
            assert!(d.spectral_radius < 1.0);
            assert!(
                (d.spectral_radius - (1.0 - t)).abs() < 2.0 * t * t,
                "{scheme:?} T={t}: {}",
                d.spectral_radius
            );
            series.push(d.radius);
            lyap_gaps.push((d.lyapunov.radius / cont.continuous.radius_infimum - 1.0).abs());
        }
        // Series radius: T Σ‖A_d^k‖ δ → ∫‖e^{A_e s}‖ds δ. The sequence contracts, and lies
        // within 1 % of the (0.5 %-conservative) convolution bound.
        assert!(
            (series[2] - series[1]).abs() < (series[1] - series[0]).abs(),
            "{scheme:?} {series:?}"
        );
        assert!(
            (series[2] / conv - 1.0).abs() < 0.01,
            "{scheme:?} {series:?} vs {conv}"
        );
        // Lyapunov radius → 2(λ_P⁺)^{3/2}δ/√λ_P⁻, the continuous infimum over λ.
        assert!(
            lyap_gaps[2] < lyap_gaps[1] && lyap_gaps[1] < lyap_gaps[0],
            "{scheme:?} {lyap_gaps:?}"
        );
        assert!(lyap_gaps[2] < 0.02, "{scheme:?} {lyap_gaps:?}");
        println!(
            "{scheme:?}: series {series:?} (convolution {conv:.4e}), Lyapunov gaps {lyap_gaps:?}"
        );
    }
}

/// Random vector of norm exactly `bound` (disturbances on the boundary are the worst for the norm).
fn on_sphere(rng: &mut ChaCha8Rng, n: usize, bound: f64) -> DVector<f64> {
    let v = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
    let norm = v.norm();
    if norm == 0.0 { v } else { v * (bound / norm) }
}

#[test]
fn linear_recursion_stays_inside_the_sampled_radius() {
    let t = 0.01;
    let delta_d = 1e-9;
    let mut input = unicycle(Some(sampled(
        t,
        Integrator::Rk4,
        SampledNoise::Direct {
            delta: delta_d,
            gain: None,
        },
    )));
    input.initial_error = 1e-6;
    let c = certify(&input).unwrap();
    let d = c.sampled.unwrap();
    let a_d = DMatrix::from_fn(8, 8, |i, j| d.a_d[i][j]);
    let k_star = d.samples_to_enter.unwrap() as usize;
    let limit = (1.0 + d.margin) * d.radius;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        let mut e = on_sphere(&mut rng, 8, 1e-6);
        for k in 0..k_star + 3000 {
            if k >= k_star {
                worst = worst.max(e.norm());
                assert!(e.norm() <= limit, "sample {k}: {} > {limit}", e.norm());
            }
            e = &a_d * e + on_sphere(&mut rng, 8, delta_d);
        }
    }
    assert!(worst > 0.0);
    println!(
        "k* = {k_star}, worst/limit = {:.3}, series radius {:.3e}, Lyapunov radius {:.3e}",
        worst / limit,
        d.radius,
        d.lyapunov.radius
    );
    assert!(d.radius <= d.lyapunov.radius);
}

#[test]
fn sampled_loop_on_the_circle_stays_inside_the_radius() {
    // The whole loop of the paper's example in Brunovsky coordinates: unit-circle
    // reference, the observer integrated on the cloud, random bounded errors on
    // v, ẑ⁺ and y as CKKS would add.
    for scheme in [Integrator::Euler, Integrator::Rk4] {
        circle_loop(scheme);
    }
}

fn circle_loop(scheme: Integrator) {
    let t = 0.01;
    let (nv, nz, ny) = (1e-7, 1e-7, 1e-7);
    let mut s = sampled(
        t,
        scheme.clone(),
        SampledNoise::Channels {
            v: nv,
            z: nz,
            y: ny,
        },
    );
    // ‖z_ref‖ = √2, ‖v_ref‖ = 1, ‖v̇_ref‖ = 1 for the circle.
    s.reference = Some(ReferenceBound {
        z_ref: 2f64.sqrt(),
        v_ref: 1.0,
        v_ref_rate: 1.0,
    });
    let mut input = unicycle(Some(s));
    let zref = |tk: f64| DVector::from_vec(vec![tk.sin(), tk.cos(), -tk.cos(), tk.sin()]);
    let vref = |tk: f64| DVector::from_vec(vec![-tk.sin(), tk.cos()]);
    // Observer initialized at the first measurement (paper-notes.md).
    let mut state = Loop {
        z: DVector::from_vec(vec![0.5, 0.8, 3.5, 0.5]),
        zh: DVector::zeros(4),
    };
    state.zh[0] = state.z[0];
    state.zh[2] = state.z[2];
    input.initial_error = error(&state, &zref(0.0)).norm();
    let c = certify(&input).unwrap();
    let d = c.sampled.unwrap();
    let k_star = d.samples_to_enter.unwrap() as usize;
    let limit = (1.0 + d.margin) * d.radius;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut worst: f64 = 0.0;
    for k in 0..k_star + 2000 {
        let tk = k as f64 * t;
        // The reference moves with its true v_ref(t); the loop holds v_ref(t_k).
        let e = error(&state, &zref(tk)).norm();
        if k >= k_star {
            worst = worst.max(e);
            assert!(e <= limit, "{scheme:?} sample {k}: {e} > {limit}");
        }
        let w_v = on_sphere(&mut rng, 2, nv);
        let w_z = on_sphere(&mut rng, 4, nz);
        let w_y = on_sphere(&mut rng, 2, ny);
        loop_step(
            &mut state,
            t,
            &scheme,
            &zref(tk),
            &vref(tk),
            (&w_v, &w_z, &w_y),
        );
    }
    println!(
        "{scheme:?}: k* = {k_star} ({:.2} s), worst ‖e‖ = {worst:.3e}, worst/limit = {:.3}, noise radius {:.3e}, reference radius {:.3e}",
        k_star as f64 * t,
        worst / limit,
        d.radius_noise.radius,
        d.radius_reference
    );
    // The reference-driven (sampling) term dominates the CKKS-sized noise at T = 0.01.
    assert!(d.radius_reference > d.radius_noise.radius);
}

#[test]
fn unicycle_sampled_certificates_print() {
    // The numbers quoted in docs/certificate.md (δ = 1e-9, T = 0.01, circle reference).
    for scheme in [Integrator::Euler, Integrator::Rk4] {
        let (rho, lyapunov, noise, reference, entry) = match scheme {
            Integrator::Euler => (0.98991, 0.657, 2.90e-7, 3.13e-2, 742),
            _ => (0.99015, 10.6, 2.90e-7, 6.52e-2, 675),
        };
        let mut s = sampled(
            t_doc(),
            scheme,
            SampledNoise::Channels {
                v: 1e-9,
                z: 1e-9,
                y: 1e-9,
            },
        );
        s.reference = Some(ReferenceBound {
            z_ref: 2f64.sqrt(),
            v_ref: 1.0,
            v_ref_rate: 1.0,
        });
        let c = certify(&unicycle(Some(s))).unwrap();
        let d = c.sampled.as_ref().unwrap();
        assert!(d.radius_noise.radius < d.lyapunov.radius);
        // The table of docs/certificate.md §6, to the digits it prints.
        assert_printed(d.spectral_radius, rho, 5);
        assert_printed(d.lyapunov.radius, lyapunov, 3);
        assert_printed(d.radius_noise.radius, noise, 3);
        assert_printed(d.radius_reference, reference, 3);
        assert_eq!(d.samples_to_enter, Some(entry));
        // The printout shows those numbers and says what they leave out.
        let text = c.to_text();
        println!("{text}");
        for line in [
            format!("spectral radius of A_d     {:.9}", d.spectral_radius),
            format!("radius (Lyapunov)          {:.6e}", d.lyapunov.radius),
            format!("radius (series, noise)     {:.6e}", d.radius_noise.radius),
            format!("radius (series, reference) {:.6e}", d.radius_reference),
            format!("after {entry} samples"),
            "sampled model: v held over each sample".to_string(),
            "the plant realizing v exactly".to_string(),
            "no loop mismatch given".to_string(),
        ] {
            assert!(text.contains(&line), "the printout lacks {line:?}:\n{text}");
        }
    }
}

/// `got` rounds to `printed` at `digits` significant digits.
fn assert_printed(got: f64, printed: f64, digits: i32) {
    let unit = 10f64.powi(printed.abs().log10().floor() as i32 - digits + 1);
    assert!(
        (got - printed).abs() <= 0.5 * unit * (1.0 + 1e-9),
        "{got:e} does not print as {printed:e} at {digits} digits"
    );
}

fn t_doc() -> f64 {
    0.01
}
