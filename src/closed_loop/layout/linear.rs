//! The regions layout's sample map. With the flat input and the measurement
//! held over a sample, one sample of observer and feedback is linear in the
//! chain's inputs, so `chain_sample` — the one definition of the circuit —
//! is read off in the clear at plan time as a matrix per chain, and the
//! cloud evaluates that matrix on a ciphertext as one lane-wise product
//! whose lane groups the plant sums (see the module docs of `layout`).

use super::Groups;
use crate::closed_loop::error::LoopError;
use crate::control::{CloudGains, StepGains, chain_sample};

/// What the cloud multiplies by under a layout: the step gains, with which
/// it runs `chain_sample` (per value and packed), or the coefficients of the
/// sample's linear map as one value (regions).
#[derive(Debug, Clone, PartialEq)]
pub enum LayoutGains<G> {
    /// Step gains of every chain.
    Step(CloudGains<G>),
    /// The sample map's coefficient lanes, one value.
    Map(G),
}

impl<G> LayoutGains<G> {
    /// The same gains with every value replaced by `f` of it.
    pub fn map<H>(&self, mut f: impl FnMut(&G) -> H) -> LayoutGains<H> {
        match self {
            LayoutGains::Step(g) => LayoutGains::Step(g.map(f)),
            LayoutGains::Map(g) => LayoutGains::Map(f(g)),
        }
    }

    /// Values they consist of (what a plant sends at setup).
    pub fn values(&self) -> usize {
        let mut n = 0;
        self.map(|_| n += 1);
        n
    }
}

/// One chain's sample as a matrix: entry [o][f] is output o's coefficient
/// (ẑ⁺'s γ values, then v) on input f (ẑ's γ values, y, z_ref's γ, v_ref),
/// read off `chain_sample` at unit inputs and checked at a second point.
pub(crate) fn chain_map(g: &StepGains<f64>, order: usize) -> Result<Vec<Vec<f64>>, LoopError> {
    let inputs = 2 * order + 2;
    let run = |x: &[f64]| -> Result<Vec<f64>, LoopError> {
        let (next, v) = chain_sample(
            g,
            &x[..order],
            &x[order],
            &x[order + 1..2 * order + 1],
            &x[2 * order + 1],
        )?;
        Ok(next.into_iter().chain([v]).collect())
    };
    let mut m = vec![vec![0.0; inputs]; order + 1];
    for f in 0..inputs {
        let mut e = vec![0.0; inputs];
        e[f] = 1.0;
        for (o, y) in run(&e)?.into_iter().enumerate() {
            m[o][f] = y;
        }
    }
    let probe: Vec<f64> = (0..inputs).map(|f| 0.5 + 0.25 * f as f64).collect();
    for (o, y) in run(&probe)?.into_iter().enumerate() {
        let linear: f64 = m[o].iter().zip(&probe).map(|(a, b)| a * b).sum();
        if (y - linear).abs() > 1e-9 * (1.0 + y.abs()) {
            return Err(LoopError::NotLinear { output: o });
        }
    }
    Ok(m)
}

/// Chain `i`'s inputs from the stacked sample values.
fn chain_inputs(
    i: usize,
    order: usize,
    z_hat: &[f64],
    y: &[f64],
    z_ref: &[f64],
    v_ref: &[f64],
) -> Vec<f64> {
    let chain = |z: &[f64]| z[i * order..(i + 1) * order].to_vec();
    let mut x = chain(z_hat);
    x.push(y[i]);
    x.extend(chain(z_ref));
    x.push(v_ref[i]);
    x
}

impl Groups {
    /// Lanes of one value with `term(o, i, f)` — group o's term for input f
    /// of chain i — in lane o·T + f: ẑ's output i·γ + k and chain i's share
    /// of cloud output j (group p·γ + j·p + i) each take chain i's inputs.
    fn lay_out(&self, mut term: impl FnMut(usize, usize, usize) -> f64) -> Vec<f64> {
        let (p, order, width) = (self.chains, self.order, self.width());
        let mut lanes = vec![0.0; self.lanes()];
        for o in 0..self.outputs() {
            let i = if o < p * order {
                o / order
            } else {
                (o - p * order) % p
            };
            for f in 0..self.inputs() {
                lanes[o * width + f] = term(o, i, f);
            }
        }
        lanes
    }

    /// The coefficient lanes C of the sample map (sent once, encrypted):
    /// ẑ's outputs take their chain's row, every cloud output v's row.
    pub(crate) fn coefficient_lanes(&self, gains: &CloudGains<f64>) -> Result<Vec<f64>, LoopError> {
        let maps = gains
            .per_chain
            .iter()
            .map(|g| chain_map(g, self.order))
            .collect::<Result<Vec<_>, _>>()?;
        if maps.len() != self.chains {
            return Err(LoopError::NoChains);
        }
        let (p, order) = (self.chains, self.order);
        Ok(self.lay_out(|o, i, f| {
            let row = if o < p * order { o % order } else { order };
            maps[i][row][f]
        }))
    }

    /// A sample's value X: each term's input, scaled by Mⱼᵢ for cloud
    /// output j (rows `m`, one per output, one entry per chain).
    pub(crate) fn sample_lanes(
        &self,
        m: &[Vec<f64>],
        z_hat: &[f64],
        y: &[f64],
        z_ref: &[f64],
        v_ref: &[f64],
    ) -> Vec<f64> {
        let (p, order) = (self.chains, self.order);
        let x: Vec<Vec<f64>> = (0..p)
            .map(|i| chain_inputs(i, order, z_hat, y, z_ref, v_ref))
            .collect();
        self.lay_out(|o, i, f| {
            let scale = if o < p * order {
                1.0
            } else {
                m[(o - p * order) / p][i]
            };
            scale * x[i][f]
        })
    }

    /// The first lane of group o in the reply.
    pub(crate) fn output_lane(&self, o: usize) -> usize {
        o * self.width()
    }
}

/// Gains laid out for the cloud are as public as their values (the
/// structure, chain orders and periods, is in the public plan).
impl<G: crate::ckks::CloudHeld> crate::ckks::public::sealed::Sealed for LayoutGains<G> {}
impl<G: crate::ckks::CloudHeld> crate::ckks::CloudHeld for LayoutGains<G> {}
