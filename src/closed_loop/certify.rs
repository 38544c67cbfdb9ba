//! The practical-stability certificate of a built-in system at chosen
//! parameters: gains from the loop's design, the per-sample disturbance δ
//! from the `Bound` dry run, the sampled error matrix probed from the real
//! cloud step, and the real plant step's departure from the flat-input
//! model (the input map applied with the estimate), so the certificate
//! describes the code that runs (to first order along the reference).

use super::config::LoopConfig;
use super::error::LoopError;
use super::plan::{Plan, PlanOptions};
use crate::control::certificate::{
    Certificate, CertificateInput, Disturbance, SampledInput, SampledNoise, certify, zoh_chains,
};
use crate::control::{CloudGains, Integrator, certificate};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};

/// What `flatcrypt certify` needs.
#[derive(Debug, Clone)]
pub struct CertifyOptions {
    /// Built-in system.
    pub system: String,
    /// The loop to certify (its horizon is the stretch of reference the
    /// flatness Lipschitz constant is taken over).
    pub plan: PlanOptions,
}

/// The horizon `certify` plans over unless told otherwise, seconds.
pub const CERTIFY_HORIZON: f64 = 2.0;

/// The certificate of a built-in system.
pub fn certify_system(opts: &CertifyOptions) -> Result<Certificate, LoopError> {
    visit(&opts.system, V(opts))?
}

struct V<'a>(&'a CertifyOptions);

impl SystemVisitor for V<'_> {
    type Output = Result<Certificate, LoopError>;
    fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(self, system: &Sys) -> Self::Output {
        certificate(system, &Plan::new(system, &self.0.plan)?)
    }
}

/// The certificate for the encrypted-minus-clear error of `plan`'s loop:
/// both loops start equal, so only the CKKS noise drives it. The per-sample
/// error bound δ on every value the cloud returns is the plan's `Bound`
/// prediction; `radius_loop` includes the plant's input map evaluated at
/// the estimate ([`super::linearize::loop_mismatch`]).
pub fn certificate<Sys: FlatSystem>(system: &Sys, plan: &Plan) -> Result<Certificate, LoopError> {
    let cfg = &plan.config;
    let delta = plan.prediction.error;
    let fresh = plan.noise.fresh_error();
    let chains = system.info().chains()?;
    let (k, l): (Vec<Vec<f64>>, Vec<Vec<f64>>) = plan
        .gains
        .chains
        .iter()
        .map(|c| (c.k.clone(), c.l.clone()))
        .unzip();
    let p = chains.count() as f64;
    let n = chains.dim() as f64;
    let input = CertificateInput {
        orders: chains.orders().to_vec(),
        feedback_gains: k,
        observer_gains: l,
        // The continuous reading of a per-sample error δ: a disturbance of
        // δ/T per unit time on every channel.
        disturbance: Disturbance::Direct {
            delta: delta * (n + p).sqrt() / cfg.period,
        },
        lambda: 0.5,
        initial_error: 0.0,
        sampled: Some(SampledInput {
            period: cfg.period,
            integrator: match cfg.integrator {
                Integrator::Euler => certificate::Integrator::Euler,
                Integrator::Heun => certificate::Integrator::Heun,
                Integrator::Rk4 => certificate::Integrator::Rk4,
            },
            noise: SampledNoise::Channels {
                v: delta * p.sqrt(),
                z: delta * n.sqrt(),
                y: fresh * p.sqrt(),
            },
            reference: None,
            a_d: Some(probe_error_matrix(
                &plan.step_gains,
                chains.orders(),
                cfg.period,
            )?),
            mismatch: Some(super::linearize::loop_mismatch(system, plan)?),
            margin: 0.1,
        }),
    };
    let mut cert = certify(&input)?;
    let lipschitz = flatness_lipschitz(system, cfg)?;
    cert.flatness_lipschitz = Some(lipschitz);
    cert.radius_state = cert
        .radius_loop
        .or(cert.radius_sampled)
        .map(|r| lipschitz * r);
    cert.assumptions.push(
        "state radius: max ||dPhi||_2 over 200 reference samples (central differences) times the radius of the loop that runs; first order, valid while the ball avoids the singularities".into(),
    );
    Ok(cert)
}

/// max ‖dΦ‖₂ along the reference over the horizon, by central differences:
/// how far a Brunovsky-state error can move the system's own state.
fn flatness_lipschitz<Sys: FlatSystem>(system: &Sys, cfg: &LoopConfig) -> Result<f64, LoopError> {
    let chains = system.info().chains()?;
    let mut worst = 0.0f64;
    for k in 0..200 {
        let t = cfg.planned_horizon() * k as f64 / 200.0;
        let z = cfg.reference.sample(t, &chains)?.z_ref;
        let n = z.len();
        let h = 1e-6;
        let mut jac = nalgebra::DMatrix::zeros(system.state(&z)?.len(), n);
        for j in 0..n {
            let (mut up, mut down) = (z.clone(), z.clone());
            up[j] += h;
            down[j] -= h;
            let (a, b) = (system.state(&up)?, system.state(&down)?);
            for i in 0..a.len() {
                jac[(i, j)] = (a[i] - b[i]) / (2.0 * h);
            }
        }
        worst = worst.max(jac.singular_values().max());
    }
    Ok(worst)
}

/// The sampled error matrix of the real cloud step, by probing it with unit
/// vectors: e = (z − z_ref, z − ẑ) with the reference at zero, the plant's
/// chains advanced exactly under zero-order hold.
pub fn probe_error_matrix(
    gains: &CloudGains<f64>,
    orders: &[usize],
    period: f64,
) -> Result<Vec<Vec<f64>>, LoopError> {
    let n: usize = orders.iter().sum();
    let (phi, gamma) = zoh_chains(orders, period);
    let firsts: Vec<usize> = orders
        .iter()
        .scan(0, |s, &g| {
            let i = *s;
            *s += g;
            Some(i)
        })
        .collect();
    let mut cols = Vec::with_capacity(2 * n);
    for j in 0..2 * n {
        let mut e = vec![0.0; 2 * n];
        e[j] = 1.0;
        let z: Vec<f64> = e[..n].to_vec();
        let z_hat: Vec<f64> = (0..n).map(|i| z[i] - e[n + i]).collect();
        let y: Vec<f64> = firsts.iter().map(|&i| z[i]).collect();
        let zeros = vec![0.0; n];
        let v_ref = vec![0.0; orders.len()];
        let s = gains.sample(&z_hat, &y, &zeros, &v_ref)?;
        let zv = nalgebra::DVector::from_vec(z.clone());
        let vv = nalgebra::DVector::from_vec(s.v.clone());
        let z_next = &phi * zv + &gamma * vv;
        let mut col: Vec<f64> = z_next.iter().copied().collect();
        col.extend((0..n).map(|i| z_next[i] - s.z_hat[i]));
        cols.push(col);
    }
    Ok((0..2 * n)
        .map(|r| cols.iter().map(|c| c[r]).collect())
        .collect())
}
