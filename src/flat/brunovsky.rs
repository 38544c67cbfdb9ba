//! The Brunovsky state of a physical state: the flat outputs and their
//! derivatives up to γᵢ − 1 along the dynamics, from Taylor jets (Picard
//! iteration on the ODE with the input held), exact to rounding.

use super::{FlatError, FlatSystem};
use crate::flat::jet::Jet;

/// z = (z₁, ż₁, …, z₁^(γ₁−1), z₂, …) at state `x` with input `u` held.
pub fn brunovsky_state<Sys: FlatSystem>(
    system: &Sys,
    x: &[f64],
    u: &[f64],
) -> Result<Vec<f64>, FlatError> {
    let orders = system.info().orders;
    let top = orders.iter().copied().max().unwrap_or(1).saturating_sub(1);
    let u: Vec<Jet> = u.iter().map(|&v| Jet::constant(v, top)).collect();
    // After k rounds x(t) is exact to order k: x_{k+1} = x₀ + ∫ f(x_k, u).
    let mut xs: Vec<Jet> = x.iter().map(|&v| Jet::constant(v, 0)).collect();
    for _ in 0..top {
        let f = system.dynamics(&xs, &u)?;
        xs = f.iter().zip(x).map(|(fi, &x0)| fi.integrate(x0)).collect();
    }
    let z = system.flat_outputs(&xs)?;
    let mut out = Vec::with_capacity(orders.iter().sum());
    for (zi, &g) in z.iter().zip(orders) {
        out.extend((0..g).map(|k| zi.derivative(k).unwrap_or(0.0)));
    }
    Ok(out)
}
