//! Multiplicative depth of one sample, measured by running the generic
//! circuit on a counting scalar: ct×ct and ct×const cost one level each,
//! additions take the max. Inputs (ẑ, y, references, gains) are fresh.

use flatcrypt::control::{ChainPoles, Chains, CloudGains, Gains, Integrator, Secret, real_poles};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::{KinematicCar, Pvtol, Unicycle};
use flatcrypt::scalar::{Fault, Scalar};

/// Depth of a value (test-only; the real dry run is `scalar::Bound`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Depth(usize);

/// The operator set from the depth rules: ct×ct and ct×const cost one
/// level, additions take the max; no constant form.
impl Depth {
    fn add_value(self, r: &Depth) -> Depth {
        Depth(self.0.max(r.0))
    }
    fn sub_value(self, r: &Depth) -> Depth {
        Depth(self.0.max(r.0))
    }
    fn mul_value(self, r: &Depth) -> Depth {
        Depth(self.0.max(r.0) + 1)
    }
    fn neg_value(self) -> Depth {
        self
    }
    fn add_const(self, _: f64) -> Depth {
        self
    }
    fn sub_const(self, _: f64) -> Depth {
        self
    }
    fn mul_const(self, _: f64) -> Depth {
        Depth(self.0 + 1)
    }
    fn as_const(&self) -> Option<f64> {
        None
    }
    fn constant(_: f64) -> Depth {
        Depth(0)
    }
    fn known_zero(&self) -> bool {
        false
    }
}
flatcrypt::scalar_ops!(Depth);

impl Scalar for Depth {
    fn from_fault(_: Fault) -> Self {
        Depth(usize::MAX / 2)
    }
    fn fault(&self) -> Option<Fault> {
        None
    }
}

/// (depth of ẑ⁺, depth of v) with clear and with scalar-held gains.
fn depths(integrator: Integrator) -> [(usize, usize); 2] {
    let chains = Chains::new(&[2, 4]).unwrap();
    let poles2 = ChainPoles {
        feedback: real_poles(&[-1.0, -3.0]),
        observer: real_poles(&[-4.0, -6.0]),
    };
    let poles4 = ChainPoles {
        feedback: real_poles(&[-1.0; 4]),
        observer: real_poles(&[-4.0; 4]),
    };
    let gains = Gains::per_chain(&chains, &[poles2, poles4]).unwrap();
    let clear = CloudGains::design(&chains, &gains, 0.05, integrator).unwrap();
    let secret = clear.map(|_| Secret(Depth(0)));
    let fresh = |n: usize| vec![Depth(0); n];
    let (n, p) = (chains.dim(), chains.count());
    let deepest = |s: &flatcrypt::control::Sample<Depth>| {
        (
            s.z_hat.iter().map(|d| d.0).max().unwrap(),
            s.v.iter().map(|d| d.0).max().unwrap(),
        )
    };
    let a = clear
        .sample(&fresh(n), &fresh(p), &fresh(n), &fresh(p))
        .unwrap();
    let b = secret
        .sample(&fresh(n), &fresh(p), &fresh(n), &fresh(p))
        .unwrap();
    [deepest(&a), deepest(&b)]
}

#[test]
fn depth_per_sample_is_the_order_of_the_scheme() {
    for integrator in [Integrator::Euler, Integrator::Heun, Integrator::Rk4] {
        let p = integrator.order();
        assert_eq!(depths(integrator), [(p, 1), (p, 1)], "{integrator:?}");
    }
}

#[test]
fn the_cloud_polynomials_add_one_level_to_v() {
    // Features are fresh, v comes out of the feedback at depth 1: (30) is depth 2.
    let v = [Depth(1), Depth(1)];
    let deepest = |out: Vec<Depth>| out.iter().map(|d| d.0).max().unwrap();
    assert_eq!(
        deepest(Unicycle::default().cloud_input(&[Depth(0); 4], &v).unwrap()),
        2
    );
    assert_eq!(
        deepest(
            KinematicCar::default()
                .cloud_input(&[Depth(0); 4], &v)
                .unwrap()
        ),
        2
    );
    assert_eq!(
        deepest(Pvtol::default().cloud_input(&[Depth(0); 6], &v).unwrap()),
        2
    );
}
