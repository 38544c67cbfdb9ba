//! The built-in flat systems: self-check, the paper's unicycle maps,
//! singularity detection, the registry.

use flatcrypt::control::Chains;
use flatcrypt::flat::jet::Jet;
use flatcrypt::flat::systems::{
    self, DoubleIntegrator, KinematicCar, Pvtol, SystemVisitor, Unicycle,
};
use flatcrypt::flat::{FlatError, FlatSystem, Reference};

struct SelfCheckAll;
impl SystemVisitor for SelfCheckAll {
    type Output = (String, f64);
    fn visit<Sys: FlatSystem>(self, system: &Sys) -> (String, f64) {
        let report = flatcrypt::flat::check::self_check(system, 32, 7).expect("maps evaluate");
        assert_eq!(report.points, 32);
        // The check a plan runs passes too (it fails only beyond TOLERANCE).
        let name = system.info().name;
        flatcrypt::flat::check::verify(system).unwrap_or_else(|e| panic!("{name}: {e}"));
        (system.info().name.to_string(), report.worst())
    }
}

#[test]
fn every_built_in_system_passes_its_flatness_self_check() {
    for info in systems::all() {
        let (name, worst) = systems::visit(info.name, SelfCheckAll).unwrap();
        assert!(worst <= 1e-9, "{name}: residual {worst:e}");
    }
    // The generated inherent method runs the same check.
    assert!(Unicycle::default().self_check(8, 1).unwrap().worst() <= 1e-9);
    assert!(
        Pvtol { eps: 0.3, g: 9.81 }
            .self_check(8, 2)
            .unwrap()
            .worst()
            <= 1e-9
    );
    assert!(
        KinematicCar { wheelbase: 2.0 }
            .self_check(8, 3)
            .unwrap()
            .worst()
            <= 1e-9
    );
}

#[test]
fn a_wrong_map_fails_the_self_check() {
    // A car whose dynamics use a different wheelbase than its Ψ: flat maps no longer match.
    struct Wrong(KinematicCar);
    impl FlatSystem for Wrong {
        fn info(&self) -> flatcrypt::flat::SystemInfo {
            self.0.info()
        }
        fn dynamics<R: flatcrypt::flat::jet::Real>(
            &self,
            x: &[R],
            u: &[R],
        ) -> Result<Vec<R>, FlatError> {
            KinematicCar {
                wheelbase: self.0.wheelbase * 1.01,
            }
            .dynamics(x, u)
        }
        fn flat_outputs<R: flatcrypt::flat::jet::Real>(
            &self,
            x: &[R],
        ) -> Result<Vec<R>, FlatError> {
            self.0.flat_outputs(x)
        }
        fn state_unchecked<R: flatcrypt::flat::jet::Real>(
            &self,
            z: &[R],
        ) -> Result<Vec<R>, FlatError> {
            self.0.state_unchecked(z)
        }
        fn input<R: flatcrypt::flat::jet::Real>(
            &self,
            z: &[R],
            v: &[R],
        ) -> Result<Vec<R>, FlatError> {
            self.0.input(z, v)
        }
        fn singularity(&self, z: &[f64]) -> Result<(), FlatError> {
            self.0.singularity(z)
        }
        fn state_features<R: flatcrypt::flat::jet::Real>(
            &self,
            x: &[R],
        ) -> Result<Vec<R>, FlatError> {
            self.0.state_features(x)
        }
        fn cloud_input<S: flatcrypt::scalar::Scalar>(
            &self,
            f: &[S],
            v: &[S],
        ) -> Result<Vec<S>, FlatError> {
            self.0.cloud_input(f, v)
        }
        fn plant_input(&self, c: &[f64]) -> Result<Vec<f64>, FlatError> {
            self.0.plant_input(c)
        }
    }
    let report = flatcrypt::flat::check::self_check(&Wrong(KinematicCar::default()), 8, 5).unwrap();
    assert!(report.dynamics > 1e-4, "{report:?}");
}

#[test]
fn the_unicycle_on_the_papers_circle() {
    let sys = Unicycle::default();
    let chains = Chains::new(sys.info().orders).unwrap();
    let t = 0.4;
    let r = Reference::paper_circle().sample(t, &chains).unwrap();
    assert_eq!(r.z_ref.len(), 4);
    let want = [t.sin(), t.cos(), -t.cos(), t.sin()];
    for (a, b) in r.z_ref.iter().zip(want) {
        assert!((a - b).abs() < 1e-14);
    }
    assert!((r.v_ref[0] + t.sin()).abs() < 1e-14 && (r.v_ref[1] - t.cos()).abs() < 1e-14);
    // On the unit circle at unit rate: θ = t (mod 2π), v = 1, a = 0, ω = 1.
    let x = sys.state(&r.z_ref).unwrap();
    assert!((x[2] - t).abs() < 1e-14 && (x[3] - 1.0).abs() < 1e-14);
    let u = sys.input(&r.z_ref, &r.v_ref).unwrap();
    assert!(u[0].abs() < 1e-14 && (u[1] - 1.0).abs() < 1e-14);
    // (30) on the cloud gives the same from the features of the estimate.
    let f = sys.features(&r.z_ref).unwrap();
    assert_eq!(f.len(), 4);
    let cloud = sys.cloud_input(&f, &r.v_ref).unwrap();
    assert!((cloud[0] - u[0]).abs() < 1e-14 && (cloud[1] - u[1]).abs() < 1e-14);
}

#[test]
fn singularities_are_named_errors() {
    let sys = Unicycle::default();
    // Observer at the paper's initial estimate ẑ = 0: v = 0.
    match sys.features(&[0.0; 4]) {
        Err(FlatError::Singular {
            system: "unicycle",
            reason,
        }) => assert!(reason.contains("v = 0")),
        other => panic!("expected a singularity, got {other:?}"),
    }
    assert!(matches!(
        sys.input(&[0.0; 4], &[1.0, 0.0]),
        Err(FlatError::Singular { .. })
    ));
    // PVTOL in free fall: z̈ = (0, −g).
    let pvtol = Pvtol::default();
    let mut z = vec![0.0; 8];
    z[6] = -9.81;
    assert!(matches!(
        pvtol.state(&z),
        Err(FlatError::Singular {
            system: "pvtol",
            ..
        })
    ));
    z[6] = 0.0;
    assert!(pvtol.state(&z).is_ok());
    // Jets are checked on their values too.
    let jets: Vec<Jet> = vec![Jet::constant(0.0, 3); 4];
    assert!(sys.state(&jets).is_err());
}

#[test]
fn wrong_lengths_are_errors_not_panics() {
    let sys = DoubleIntegrator::default();
    assert!(matches!(
        sys.state(&[0.0; 3]),
        Err(FlatError::Dimension {
            expected: 4,
            got: 3,
            ..
        })
    ));
    assert!(sys.input(&[0.0; 4], &[0.0]).is_err());
    assert!(sys.dynamics(&[0.0; 4], &[0.0; 3]).is_err());
    assert!(sys.cloud_input::<f64>(&[1.0], &[0.0, 0.0]).is_err());
    assert!(Unicycle::default().plant_input(&[0.0]).is_err());
}

#[test]
fn the_registry_lists_and_finds_every_system() {
    let names: Vec<&str> = systems::all().iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        ["unicycle", "double-integrator", "kinematic-car", "pvtol"]
    );
    let pvtol = systems::by_name("pvtol").unwrap();
    assert_eq!(pvtol.orders, &[4, 4]);
    assert_eq!(pvtol.extension, &["xi", "xid"]);
    assert!(matches!(
        systems::by_name("cartpole"),
        Err(FlatError::UnknownSystem { .. })
    ));
    let text = systems::describe_all();
    assert!(
        text.contains("unicycle")
            && text.contains("z1 (γ=2)")
            && text.contains("dynamic extension: v")
    );
}
