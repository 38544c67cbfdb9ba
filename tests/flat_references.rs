//! Reference trajectories: exact derivatives from jets.

use flatcrypt::control::Chains;
use flatcrypt::flat::jet::Jet;
use flatcrypt::flat::references::{Trajectory, WaypointError, Waypoints};
use flatcrypt::flat::{FlatError, Reference};

#[test]
fn circle_derivatives_are_exact() {
    let r = Reference::circle([1.0, -2.0], 2.0, 3.0);
    let t = 0.9;
    let jets = r.at(&Jet::variable(t, 4));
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
    // An order-0 jet is the plain value.
    let plain = r.at(&Jet::constant(t, 0));
    assert_eq!(plain[0].coeffs()[0], jets[0].coeffs()[0]);
}

#[test]
fn the_figure_eight_never_stops() {
    let r = Reference::figure_eight([0.0, 0.0], 1.5, 0.5);
    let chains = Chains::new(&[2, 2]).unwrap();
    for i in 0..200 {
        let s = r.sample(i as f64 * 0.1, &chains).unwrap();
        assert!(s.z_ref[1].hypot(s.z_ref[3]) > 0.1);
    }
}

#[test]
fn rest_to_rest_starts_and_ends_at_rest() {
    let r = Reference::rest_to_rest(vec![0.0, 1.0], vec![2.0, -1.0], 1.0, 4.0, 4);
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
        Reference::rest_to_rest(vec![0.0], vec![1.0], 0.0, 0.0, 2)
            .sample(0.5, &Chains::new(&[2]).unwrap())
            .is_err()
    );
    assert!(
        Reference::paper_circle()
            .sample(0.0, &Chains::new(&[2]).unwrap())
            .is_err()
    );
}

/// A user's own trajectory: any function of time on jets.
#[derive(Debug)]
struct Parabola;
impl Trajectory for Parabola {
    fn dim(&self) -> usize {
        1
    }
    fn at(&self, t: &Jet) -> Vec<Jet> {
        vec![t.clone() * t.clone() * 0.5]
    }
}

#[test]
fn any_function_of_time_is_a_reference() {
    let r = Reference::new(Parabola);
    let handle = r.clone();
    let s = handle.sample(3.0, &Chains::new(&[2]).unwrap()).unwrap();
    assert_eq!(s.z_ref, [4.5, 3.0]);
    assert_eq!(s.v_ref, [1.0]);
}

#[test]
fn waypoints_are_smoothed_to_the_needed_order() {
    // A straight line at constant speed stays exactly that away from the
    // ends (the spline reproduces linear data there).
    let csv: String = std::iter::once("t,x,y".to_string())
        .chain(
            (0..=20).map(|i| format!("{},{},{}", i as f64 * 0.5, i as f64, 2.0 - i as f64 * 0.25)),
        )
        .collect::<Vec<_>>()
        .join("\n");
    let r = Reference::new(Waypoints::from_csv(&csv, 4).unwrap());
    let chains = Chains::new(&[4, 4]).unwrap();
    let s = r.sample(5.1, &chains).unwrap();
    let want = [10.2, 2.0, 0.0, 0.0, 2.0 - 5.1 * 0.5, -0.5, 0.0, 0.0];
    for (got, want) in s.z_ref.iter().zip(want) {
        assert!((got - want).abs() < 1e-9, "{s:?}");
    }
    // Continuity of v_ref = z^(4) across a knot, on curved data.
    let curved: String = (0..=12)
        .map(|i| format!("{},{}", i as f64, (i as f64 * 0.7).sin()))
        .collect::<Vec<_>>()
        .join("\n");
    let w = Waypoints::from_csv(&curved, 4).unwrap();
    let r = Reference::new(w);
    let one = Chains::new(&[4]).unwrap();
    for t in [3.0, 4.5, 6.0, 7.25] {
        let (a, b) = (
            r.sample(t - 1e-7, &one).unwrap(),
            r.sample(t + 1e-7, &one).unwrap(),
        );
        assert!((a.v_ref[0] - b.v_ref[0]).abs() < 1e-4, "{t}: {a:?} {b:?}");
    }
    // The spline is smooth to order 4 only: an order-5 chain is refused.
    assert!(matches!(
        r.sample(1.0, &Chains::new(&[5]).unwrap()),
        Err(FlatError::BadReference { .. })
    ));
}

#[test]
fn bad_waypoint_files_are_structured_errors() {
    let err = |text: &str| Waypoints::from_csv(text, 2).unwrap_err();
    assert!(matches!(
        err("t,x\n0,1\n1,zz\n"),
        WaypointError::NotANumber {
            line: 3,
            column: 2,
            ..
        }
    ));
    assert!(matches!(
        err("0,1\n1,2,3\n"),
        WaypointError::RowLength {
            line: 2,
            expected: 2,
            got: 3
        }
    ));
    assert!(matches!(
        err("0,1\n1,2\n1,3\n2,2\n"),
        WaypointError::NotIncreasing { line: 3, .. }
    ));
    assert!(matches!(
        err("0,1\n1,2\n"),
        WaypointError::TooFew {
            got: 2,
            needed: 4,
            ..
        }
    ));
    assert!(matches!(
        err("0,1\n1,inf\n"),
        WaypointError::NotFinite { line: 2, column: 2 }
    ));
    assert!(matches!(
        err("t\n0\n"),
        WaypointError::NoOutputs { line: 1 }
    ));
    assert!(matches!(
        Waypoints::new(vec![0.0, 1.0, 2.0], vec![vec![0.0]; 2], 1),
        Err(WaypointError::Mismatch {
            times: 3,
            points: 2
        })
    ));
    assert!(matches!(
        Waypoints::new(
            vec![0.0, 1.0, 2.0],
            vec![vec![0.0], vec![f64::NAN], vec![1.0]],
            1
        ),
        Err(WaypointError::NotFinite { line: 2, column: 2 })
    ));
    assert!(matches!(
        Waypoints::from_csv_file("no/such/file.csv", 2),
        Err(WaypointError::Io { .. })
    ));
}
