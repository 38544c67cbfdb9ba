//! How the plant step of the loop that runs departs from the certificate's
//! flat-input model, linearized along the reference: the plant computes its
//! features from the *estimate* (Φ(ẑ), extension states from the plant),
//! the cloud's polynomial and `plant_input` turn v into u, and u is held
//! over the sample on the nonlinear dynamics. The model instead advances
//! the chains by `Φz + Γv`. The difference, differentiated in
//! `e = (z − z_ref, z − ẑ)` and in the error of v, is what
//! [`crate::control::certificate::mismatch`] folds into the certificate.

use super::error::LoopError;
use super::plan::Plan;
use crate::control::certificate::{LoopMismatch, zoh_chains};
use crate::flat::{FlatError, FlatSystem, brunovsky_state};
use nalgebra::{DMatrix, DVector};

/// Central-difference step in e and η_v: small against the reference's
/// curvature, large against rounding (truncation ~h², rounding ~ε/h).
const STEP: f64 = 1e-5;
/// Fixed RK4 substeps per sample for the plant flow: deterministic (so the
/// differences are smooth) and, at T = 0.01, exact to ~1e-15 per sample.
const SUBSTEPS: usize = 32;

/// `D_k` and `d_k` of every sample of `plan`'s horizon (see [`LoopMismatch`]).
pub fn loop_mismatch<Sys: FlatSystem>(
    system: &Sys,
    plan: &Plan,
) -> Result<LoopMismatch, LoopError> {
    let info = system.info();
    let chains = info.chains()?;
    let (n, p) = (chains.dim(), chains.count());
    let cfg = &plan.config;
    let (phi, gamma) = zoh_chains(chains.orders(), cfg.period);
    let mut state = Vec::with_capacity(cfg.planned_steps());
    let mut input_noise = Vec::with_capacity(cfg.planned_steps());
    for k in 0..cfg.planned_steps() {
        let t = k as f64 * cfg.period;
        let r = cfg.reference.sample(t, &chains)?;
        // The departure of the real plant step from the model's at
        // (e, η_v) around the reference.
        let departure = |e: &[f64], eta: &[f64]| -> Result<DVector<f64>, LoopError> {
            let z: Vec<f64> = (0..n).map(|i| r.z_ref[i] + e[i]).collect();
            let z_hat: Vec<f64> = (0..n).map(|i| z[i] - e[n + i]).collect();
            let v_ref: Vec<f64> = r.v_ref.iter().zip(eta).map(|(a, b)| a + b).collect();
            // The cloud's v (the observer update does not reach the plant).
            let firsts: Vec<f64> = (0..p).map(|i| z[chains.range(i).start]).collect();
            let v = plan.step_gains.sample(&z_hat, &firsts, &r.z_ref, &v_ref)?.v;
            let real = plant_step(system, &z, &z_hat, &v, cfg.period)?;
            let model = &phi * DVector::from_column_slice(&z) + &gamma * DVector::from_vec(v);
            Ok(DVector::from_vec(real) - model)
        };
        let column =
            |dir: &dyn Fn(f64) -> (Vec<f64>, Vec<f64>)| -> Result<DVector<f64>, LoopError> {
                let (e_up, eta_up) = dir(STEP);
                let (e_down, eta_down) = dir(-STEP);
                Ok((departure(&e_up, &eta_up)? - departure(&e_down, &eta_down)?) / (2.0 * STEP))
            };
        let mut d = DMatrix::zeros(n, 2 * n);
        for j in 0..2 * n {
            let col = column(&|h| {
                let mut e = vec![0.0; 2 * n];
                e[j] = h;
                (e, vec![0.0; p])
            })?;
            d.set_column(j, &col);
        }
        let mut dv = DMatrix::zeros(n, p);
        for j in 0..p {
            let col = column(&|h| {
                let mut eta = vec![0.0; p];
                eta[j] = h;
                (vec![0.0; 2 * n], eta)
            })?;
            dv.set_column(j, &col);
        }
        state.push(crate::control::certificate::rows(&d));
        input_noise.push(crate::control::certificate::rows(&dv));
    }
    Ok(LoopMismatch { state, input_noise })
}

/// The plant's Brunovsky state one sample later when the loop that runs
/// applies flat input `v` at true state `z` and estimate `z_hat`.
pub fn plant_step<Sys: FlatSystem>(
    system: &Sys,
    z: &[f64],
    z_hat: &[f64],
    v: &[f64],
    period: f64,
) -> Result<Vec<f64>, FlatError> {
    let info = system.info();
    let x = system.state(z)?;
    // As the plant does: Φ(ẑ), the extension states (controller
    // integrators) taken from the plant itself.
    let mut x_hat = system.state_unchecked(z_hat)?;
    for e in info.extension {
        if let Some(i) = info.states.iter().position(|s| s == e) {
            x_hat[i] = x[i];
        }
    }
    let features = system.state_features(&x_hat)?;
    let u = system.plant_input(&system.cloud_input(&features, v)?)?;
    let x_next = flow(system, &x, &u, period)?;
    brunovsky_state(system, &x_next, &u)
}

/// The dynamics over one sample with `u` held, classical RK4 on
/// [`SUBSTEPS`] equal steps.
fn flow<Sys: FlatSystem>(
    system: &Sys,
    x: &[f64],
    u: &[f64],
    period: f64,
) -> Result<Vec<f64>, FlatError> {
    let h = period / SUBSTEPS as f64;
    let f = |x: &[f64]| system.dynamics(x, u);
    let axpy = |x: &[f64], k: &[f64], a: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(x, k)| x + a * k).collect()
    };
    let mut x = x.to_vec();
    for _ in 0..SUBSTEPS {
        let k1 = f(&x)?;
        let k2 = f(&axpy(&x, &k1, h / 2.0))?;
        let k3 = f(&axpy(&x, &k2, h / 2.0))?;
        let k4 = f(&axpy(&x, &k3, h))?;
        for i in 0..x.len() {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    Ok(x)
}
