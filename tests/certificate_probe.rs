//! The sampled error matrix probed from the real cloud code (the generic
//! observer/feedback step run in f64 on unit vectors) equals the
//! certificate's own model of the sampled loop, for every integrator: the
//! certificate describes the code that runs.

use flatcrypt::closed_loop::Design;
use flatcrypt::closed_loop::LoopConfig;
use flatcrypt::closed_loop::certify::probe_error_matrix;
use flatcrypt::control::certificate::{self, chain_system, sampled_error_system};
use flatcrypt::control::{CloudGains, Integrator};
use flatcrypt::flat::FlatSystem;
use flatcrypt::flat::systems::{Pvtol, Unicycle};
use nalgebra::DMatrix;

fn agree<Sys: FlatSystem>(system: &Sys) {
    let orders = system.info().orders.to_vec();
    let n: usize = orders.iter().sum();
    for (ours, theirs) in [
        (Integrator::Euler, certificate::Integrator::Euler),
        (Integrator::Heun, certificate::Integrator::Heun),
        (Integrator::Rk4, certificate::Integrator::Rk4),
    ] {
        let cfg = LoopConfig {
            integrator: ours,
            ..LoopConfig::default()
        };
        let chains = system.info().chains().unwrap();
        let designed = Design::DefaultPoles.gains(&chains).unwrap();
        let gains = CloudGains::design(&chains, &designed, cfg.period, cfg.integrator).unwrap();
        let probed = probe_error_matrix(&gains, &orders, cfg.period).unwrap();
        let probed = DMatrix::from_fn(2 * n, 2 * n, |i, j| probed[i][j]);
        let k: Vec<Vec<f64>> = gains.per_chain.iter().map(|c| c.k.clone()).collect();
        let l: Vec<Vec<f64>> = gains
            .per_chain
            .iter()
            .map(|c| c.t_l.iter().map(|x| x / cfg.period).collect())
            .collect();
        let model =
            sampled_error_system(&chain_system(&orders, &k, &l).unwrap(), cfg.period, &theirs)
                .unwrap()
                .a_d;
        let diff = (&model - &probed).abs().max();
        assert!(
            diff < 1e-12,
            "{ours:?}: model and cloud code differ by {diff:e}"
        );
    }
}

#[test]
fn the_probed_cloud_step_is_the_certified_model() {
    agree(&Unicycle::default());
    agree(&Pvtol::default());
}
