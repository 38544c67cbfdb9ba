//! Closed-loop eigenvalues of the designed gains, checked numerically.

use flatcrypt::control::{
    ChainGains, ChainPoles, Chains, Gains, Pole, acker, eig, lqr, real_poles,
};
use nalgebra::DMatrix;
use proptest::prelude::*;

/// Every wanted pole matched by a distinct computed eigenvalue within `tol`.
fn assert_same_spectrum(got: &[Pole], want: &[Pole], tol: f64) {
    assert_eq!(got.len(), want.len());
    let mut used = vec![false; got.len()];
    for w in want {
        let hit = (0..got.len())
            .filter(|&i| !used[i])
            .min_by(|&i, &j| (got[i] - w).norm().total_cmp(&(got[j] - w).norm()))
            .expect("a free eigenvalue");
        assert!(
            (got[hit] - w).norm() <= tol * (1.0 + w.norm()),
            "wanted {w}, closest {}; all {got:?}",
            got[hit]
        );
        used[hit] = true;
    }
}

/// A pole set of size `n`: real poles and conjugate pairs, all stable.
fn pole_set(n: usize) -> impl Strategy<Value = Vec<Pole>> {
    prop::collection::vec((-5.0..-0.2f64, 0.0..3.0f64, any::<bool>()), n).prop_map(move |draws| {
        let mut poles = Vec::new();
        for (re, im, pair) in draws {
            if poles.len() == n {
                break;
            }
            if pair && poles.len() + 2 <= n {
                poles.push(Pole::new(re, im));
                poles.push(Pole::new(re, -im));
            } else {
                poles.push(Pole::new(re, 0.0));
            }
        }
        poles
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn chain_gains_place_feedback_and_observer_poles(
        (order, feedback, observer) in (1usize..=5).prop_flat_map(|n| (Just(n), pole_set(n), pole_set(n)))
    ) {
        let chains = Chains::new(&[order]).unwrap();
        let ss = chains.to_state_space();
        let g = Gains::per_chain(&chains, &[ChainPoles { feedback: feedback.clone(), observer: observer.clone() }]).unwrap();
        // Repeated poles are ill-conditioned: eigenvalues move by ~ eps^(1/multiplicity).
        let tol = 1e-6_f64.max(1e-15_f64.powf(1.0 / order as f64) * 20.0);
        assert_same_spectrum(&eig(&(&ss.a - &ss.b * g.k_matrix())).unwrap(), &feedback, tol);
        assert_same_spectrum(&eig(&(&ss.a - g.l_matrix() * &ss.c)).unwrap(), &observer, tol);
        // Ackermann on the same chain agrees with the reversed coefficients.
        let k = acker(&ss.a, &ss.b, &feedback).unwrap();
        for (a, b) in k.iter().zip(&g.chains[0].k) {
            prop_assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()));
        }
    }
}

#[test]
fn the_papers_unicycle_design() {
    let chains = Chains::new(&[2, 2]).unwrap();
    let poles = ChainPoles {
        feedback: real_poles(&[-1.0, -3.0]),
        observer: real_poles(&[-4.0, -6.0]),
    };
    let g = Gains::uniform(&chains, &poles).unwrap();
    assert_eq!(
        g.chains[1],
        ChainGains {
            k: vec![3.0, 4.0],
            l: vec![10.0, 24.0]
        }
    );
    let ss = chains.to_state_space();
    let closed = &ss.a - &ss.b * g.k_matrix();
    assert_same_spectrum(
        &eig(&closed).unwrap(),
        &real_poles(&[-1.0, -3.0, -1.0, -3.0]),
        1e-9,
    );
    let obs = &ss.a - g.l_matrix() * &ss.c;
    assert_same_spectrum(
        &eig(&obs).unwrap(),
        &real_poles(&[-4.0, -6.0, -4.0, -6.0]),
        1e-9,
    );
}

#[test]
fn repeated_and_complex_poles_on_a_long_chain() {
    let poles = vec![
        Pole::new(-2.0, 1.0),
        Pole::new(-2.0, -1.0),
        Pole::new(-2.0, 1.0),
        Pole::new(-2.0, -1.0),
    ];
    let g = ChainGains::from_poles(
        4,
        &ChainPoles {
            feedback: poles.clone(),
            observer: real_poles(&[-3.0; 4]),
        },
    )
    .unwrap();
    let ss = Chains::new(&[4]).unwrap().to_state_space();
    let k = DMatrix::from_row_slice(1, 4, &g.k);
    assert_same_spectrum(&eig(&(&ss.a - &ss.b * k)).unwrap(), &poles, 1e-5);
}

#[test]
fn lqr_on_a_multi_input_system_stabilizes_and_solves_the_riccati_equation() {
    // Two chains (2, 3) with an unstable coupling.
    let mut ss = Chains::new(&[2, 3]).unwrap().to_state_space();
    ss.a[(1, 2)] = 0.5;
    ss.a[(4, 0)] = 1.0;
    let q = DMatrix::identity(5, 5);
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0]));
    let sol = lqr(&ss.a, &ss.b, &q, &r).unwrap();
    assert!(sol.poles.iter().all(|p| p.re < 0.0));
    let res = ss.a.transpose() * &sol.s + &sol.s * &ss.a
        - &sol.s * &ss.b * r.clone().try_inverse().unwrap() * ss.b.transpose() * &sol.s
        + &q;
    assert!(res.norm() < 1e-8, "residual {}", res.norm());
    // Wrong shape is an error, not a panic.
    assert!(lqr(&ss.a, &ss.b, &DMatrix::identity(4, 4), &r).is_err());
}
