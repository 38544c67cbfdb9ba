//! Reference trajectories: exact derivatives from jets.

use flatcrypt::control::Chains;
use flatcrypt::flat::Reference;
use flatcrypt::flat::jet::Jet;

#[test]
fn circle_derivatives_are_exact() {
    let r = Reference::Circle {
        center: [1.0, -2.0],
        radius: 2.0,
        rate: 3.0,
    };
    let t = 0.9;
    let jets = r.at(Jet::variable(t, 4));
    for k in 0..=4 {
        // d^k/dt^k sin(ωt) = ω^k sin(ωt + kπ/2)
        let phase = 3.0 * t + k as f64 * std::f64::consts::FRAC_PI_2;
        let (dx, dy) = (
            2.0 * 3f64.powi(k as i32) * phase.sin(),
            -2.0 * 3f64.powi(k as i32) * phase.cos(),
        );
        let (ox, oy) = if k == 0 { (1.0, -2.0) } else { (0.0, 0.0) };
        assert!((jets[0].derivative(k).unwrap() - dx - ox).abs() < 1e-11);
        assert!((jets[1].derivative(k).unwrap() - dy - oy).abs() < 1e-11);
    }
    // Plain f64 evaluation is the same function.
    let plain = r.at(t);
    assert_eq!(plain[0], jets[0].coeffs()[0]);
}

#[test]
fn the_figure_eight_never_stops() {
    let r = Reference::FigureEight {
        center: [0.0, 0.0],
        size: 1.5,
        rate: 0.5,
    };
    let chains = Chains::new(&[2, 2]).unwrap();
    for i in 0..200 {
        let s = r.sample(i as f64 * 0.1, &chains).unwrap();
        assert!(s.z_ref[1].hypot(s.z_ref[3]) > 0.1);
    }
}

#[test]
fn rest_to_rest_starts_and_ends_at_rest() {
    let r = Reference::RestToRest {
        from: vec![0.0, 1.0],
        to: vec![2.0, -1.0],
        start: 1.0,
        duration: 4.0,
        smoothness: 4,
    };
    let chains = Chains::new(&[4, 4]).unwrap();
    let near = |t: f64| r.sample(t, &chains).unwrap();
    for (t, pos) in [
        (1.0, [0.0, 1.0]),
        (5.0, [2.0, -1.0]),
        (0.0, [0.0, 1.0]),
        (9.0, [2.0, -1.0]),
    ] {
        let s = near(t);
        assert!(
            (s.z_ref[0] - pos[0]).abs() < 1e-12 && (s.z_ref[4] - pos[1]).abs() < 1e-12,
            "{t}: {s:?}"
        );
    }
    // Just inside the ends derivatives 1..=3 are (nearly) zero and v_ref = z^(4) is
    // small (it is only continuous, vanishing linearly); in the middle they are not.
    let s = near(1.0 + 1e-3);
    assert!(s.z_ref[1..4].iter().all(|d| d.abs() < 1e-3), "{s:?}");
    assert!(
        s.v_ref.iter().all(|d| d.abs() < 0.05) && s.v_ref[0] > 0.0,
        "{s:?}"
    );
    let mid = near(3.0);
    assert!((mid.z_ref[0] - 1.0).abs() < 1e-12 && mid.z_ref[1] > 0.5);
    assert!(
        Reference::RestToRest {
            from: vec![0.0],
            to: vec![1.0],
            start: 0.0,
            duration: 0.0,
            smoothness: 2
        }
        .sample(0.5, &Chains::new(&[2]).unwrap())
        .is_err()
    );
    assert!(
        Reference::paper_circle()
            .sample(0.0, &Chains::new(&[2]).unwrap())
            .is_err()
    );
}
