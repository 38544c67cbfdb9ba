//! One sample of the observer + feedback against textbook Runge–Kutta stage
//! forms on the assembled matrices, and against the exact flow.

use flatcrypt::control::{ChainPoles, Chains, CloudGains, Gains, Integrator, Secret, real_poles};
use nalgebra::{DMatrix, DVector};

struct Setup {
    chains: Chains,
    gains: Gains<f64>,
    z_hat: Vec<f64>,
    y: Vec<f64>,
    z_ref: Vec<f64>,
    v_ref: Vec<f64>,
}

fn setup() -> Setup {
    let chains = Chains::new(&[2, 3]).unwrap();
    let gains = Gains::per_chain(
        &chains,
        &[
            ChainPoles {
                feedback: real_poles(&[-1.0, -3.0]),
                observer: real_poles(&[-4.0, -6.0]),
            },
            ChainPoles {
                feedback: real_poles(&[-1.0, -2.0, -3.0]),
                observer: real_poles(&[-5.0, -6.0, -7.0]),
            },
        ],
    )
    .unwrap();
    Setup {
        chains,
        gains,
        z_hat: vec![0.3, -0.2, 1.0, 0.5, -0.4],
        y: vec![0.5, 0.8],
        z_ref: vec![0.1, 0.2, 0.9, -0.1, 0.3],
        v_ref: vec![0.7, -0.6],
    }
}

/// The observer ODE of the sample (v, y held): ż = M z + c, assembled densely.
fn affine_ode(s: &Setup) -> (DMatrix<f64>, DVector<f64>, Vec<f64>) {
    let ss = s.chains.to_state_space();
    let (k, l) = (s.gains.k_matrix(), s.gains.l_matrix());
    let e = DVector::from_vec(s.z_hat.clone()) - DVector::from_vec(s.z_ref.clone());
    let v = DVector::from_vec(s.v_ref.clone()) - &k * e;
    let m = &ss.a - &l * &ss.c;
    let c = &ss.b * &v + &l * DVector::from_vec(s.y.clone());
    (m, c, v.iter().copied().collect())
}

fn textbook(s: &Setup, integrator: Integrator, t: f64) -> Vec<f64> {
    let (m, c, _) = affine_ode(s);
    let f = |z: &DVector<f64>| &m * z + &c;
    let z = DVector::from_vec(s.z_hat.clone());
    let next = match integrator {
        Integrator::Euler => &z + f(&z) * t,
        Integrator::Heun => {
            let k1 = f(&z);
            let k2 = f(&(&z + &k1 * t));
            &z + (k1 + k2) * (t / 2.0)
        }
        Integrator::Rk4 => {
            let k1 = f(&z);
            let k2 = f(&(&z + &k1 * (t / 2.0)));
            let k3 = f(&(&z + &k2 * (t / 2.0)));
            let k4 = f(&(&z + &k3 * t));
            &z + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (t / 6.0)
        }
    };
    next.iter().copied().collect()
}

#[test]
fn every_integrator_equals_its_textbook_stage_form() {
    let s = setup();
    let (_, _, v_want) = affine_ode(&s);
    for integrator in [Integrator::Euler, Integrator::Heun, Integrator::Rk4] {
        let t = 0.05;
        let cloud = CloudGains::design(&s.chains, &s.gains, t, integrator).unwrap();
        let out = cloud.sample(&s.z_hat, &s.y, &s.z_ref, &s.v_ref).unwrap();
        let want = textbook(&s, integrator, t);
        for (a, b) in out.z_hat.iter().zip(&want) {
            assert!((a - b).abs() < 1e-13, "{integrator:?}: {a} vs {b}");
        }
        for (a, b) in out.v.iter().zip(&v_want) {
            assert!((a - b).abs() < 1e-13);
        }
        // The same circuit with gains carried as scalar values.
        let secret = cloud.map(|g| Secret(*g));
        let out2 = secret.sample(&s.z_hat, &s.y, &s.z_ref, &s.v_ref).unwrap();
        assert_eq!(out2, out);
    }
}

/// Max deviation of one sample of length `t` from the exact flow of the held-input ODE.
fn error_against_exact_flow(s: &Setup, integrator: Integrator, t: f64) -> f64 {
    let (m, c, _) = affine_ode(s);
    // Exact flow of ż = Mz + c via the augmented matrix exponential.
    let n = m.nrows();
    let mut aug = DMatrix::zeros(n + 1, n + 1);
    aug.view_mut((0, 0), (n, n)).copy_from(&(&m * t));
    aug.view_mut((0, n), (n, 1)).copy_from(&(&c * t));
    let exact = aug.exp() * DVector::from_vec(s.z_hat.clone()).push(1.0);
    let out = CloudGains::design(&s.chains, &s.gains, t, integrator)
        .unwrap()
        .sample(&s.z_hat, &s.y, &s.z_ref, &s.v_ref)
        .unwrap();
    out.z_hat
        .iter()
        .zip(exact.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn local_error_has_the_order_of_the_scheme() {
    let s = setup();
    for integrator in [Integrator::Euler, Integrator::Heun, Integrator::Rk4] {
        let (coarse, fine) = (
            error_against_exact_flow(&s, integrator, 0.01),
            error_against_exact_flow(&s, integrator, 0.005),
        );
        // Local error O(T^(p+1)): halving T divides it by about 2^(p+1).
        let rate = (coarse / fine).log2();
        let p = integrator.order() as f64;
        assert!(
            (rate - (p + 1.0)).abs() < 0.3,
            "{integrator:?}: rate {rate}, errors {coarse} {fine}"
        );
    }
}

#[test]
fn bad_shapes_and_periods_are_errors() {
    let s = setup();
    assert!(CloudGains::design(&s.chains, &s.gains, 0.0, Integrator::Euler).is_err());
    assert!(CloudGains::design(&s.chains, &s.gains, f64::NAN, Integrator::Euler).is_err());
    let cloud = CloudGains::design(&s.chains, &s.gains, 0.1, Integrator::Heun).unwrap();
    assert!(
        cloud
            .sample(&s.z_hat[..4], &s.y, &s.z_ref, &s.v_ref)
            .is_err()
    );
    assert!(
        cloud
            .sample(&s.z_hat, &s.y[..1], &s.z_ref, &s.v_ref)
            .is_err()
    );
    assert!(cloud.sample(&s.z_hat, &s.y, &s.z_ref, &[]).is_err());
    assert_eq!("RK4".parse::<Integrator>(), Ok(Integrator::Rk4));
    assert!("rk5".parse::<Integrator>().is_err());
}
