//! One sample of the observer with the feedback inside, by an explicit
//! scheme with plain step constants, so that it stays a polynomial circuit.
//!
//! Over a sample [t, t + T] the flat input v (15) and the measurement y are
//! held (zero-order hold, as the plant applies its input), so the observer
//! ODE is linear with constant input: ż̂ = M ẑ + b, M = A − LC. Every explicit
//! Runge–Kutta method of order p ≤ 4 with p stages is then exactly the Taylor
//! polynomial of the flow, ẑ⁺ = ẑ + Σⱼ₌₁ᵖ Tʲ Mʲ⁻¹ f(ẑ)/j!, evaluated here by
//! Horner: κ₁ = T f(ẑ), acc ← κ₁ + (T/m)·M acc for m = p, …, 2, ẑ⁺ = ẑ + acc.
//! Euler (p = 1), Heun (p = 2) and RK4 (p = 4) give the same numbers as their
//! textbook stage forms, at fewer multiplications and with no κ₄.
//!
//! T is folded into the gains at design time ([`StepGains::design`]): the
//! cloud gets T·K, T·L and (T/m)·L, so a step constant never multiplies a
//! gain on the cloud. Multiplicative depth per sample (fresh inputs, a
//! ct×ct or ct×const product costs one level): Euler 1, Heun 2, RK4 4, the
//! same with clear and with encrypted gains; v itself has depth 1.

use super::observer::{Gain, feedback, shift_and_inject};
use super::{ChainGains, Chains, ControlError, Gains};
use crate::scalar::Scalar;
use std::str::FromStr;

/// Explicit scheme integrating the observer over one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Integrator {
    /// Explicit Euler: order 1, depth 1.
    Euler,
    /// Heun (explicit trapezoid): order 2, depth 2.
    Heun,
    /// Classical Runge–Kutta: order 4, depth 4.
    Rk4,
}

impl Integrator {
    /// Order p (= multiplicative depth of one sample).
    pub fn order(self) -> usize {
        match self {
            Integrator::Euler => 1,
            Integrator::Heun => 2,
            Integrator::Rk4 => 4,
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Heun => "heun",
            Integrator::Rk4 => "rk4",
        }
    }
}

impl FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "euler" => Ok(Integrator::Euler),
            "heun" => Ok(Integrator::Heun),
            "rk4" => Ok(Integrator::Rk4),
            other => Err(format!("unknown integrator {other:?} (euler, heun, rk4)")),
        }
    }
}

/// The gains of one chain as one sample of one integrator needs them, with
/// every constant product formed in the clear at design time. The plant may
/// `map` these to encrypted values before sending them to the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct StepGains<G> {
    /// Sample period T (a plain constant).
    pub step: f64,
    /// K, for the flat input v sent to the plant.
    pub k: Vec<G>,
    /// T·K, for the term T·v inside the step.
    pub t_k: Vec<G>,
    /// T·L, for κ₁ = T f(ẑ).
    pub t_l: Vec<G>,
    /// (T/m)·L for m = 2, …, p (Horner factors; empty for Euler).
    pub horner_l: Vec<Vec<G>>,
}

impl StepGains<f64> {
    /// Folds T and the Horner constants into K and L of one chain.
    pub fn design(
        gains: &ChainGains<f64>,
        step: f64,
        integrator: Integrator,
    ) -> Result<Self, ControlError> {
        if !(step > 0.0 && step.is_finite()) {
            return Err(ControlError::BadStep { step });
        }
        let scaled = |g: &[f64], c: f64| g.iter().map(|x| x * c).collect::<Vec<_>>();
        Ok(StepGains {
            step,
            k: gains.k.clone(),
            t_k: scaled(&gains.k, step),
            t_l: scaled(&gains.l, step),
            horner_l: (2..=integrator.order())
                .map(|m| scaled(&gains.l, step / m as f64))
                .collect(),
        })
    }
}

impl<G> StepGains<G> {
    /// The same gains with every entry converted (e.g. encrypted by the plant).
    pub fn map<H>(&self, mut f: impl FnMut(&G) -> H) -> StepGains<H> {
        let mut conv = |v: &[G]| v.iter().map(&mut f).collect::<Vec<H>>();
        StepGains {
            step: self.step,
            k: conv(&self.k),
            t_k: conv(&self.t_k),
            t_l: conv(&self.t_l),
            horner_l: self.horner_l.iter().map(|l| conv(l)).collect(),
        }
    }
}

/// One sample on one chain: returns (ẑ⁺, v), with v from (15) at ẑ and held
/// over the sample. `y` is the measured flat output.
pub fn chain_sample<S: Scalar, G: Gain<S>>(
    g: &StepGains<G>,
    z_hat: &[S],
    y: &S,
    z_ref: &[S],
    v_ref: &S,
) -> Result<(Vec<S>, S), ControlError> {
    let t = g.step;
    let order = z_hat.len();
    for (what, len) in [("gain T·L", g.t_l.len()), ("gain T·K", g.t_k.len())] {
        if len != order {
            return Err(ControlError::Dimension {
                what,
                expected: order,
                got: len,
            });
        }
    }
    if let Some(bad) = g.horner_l.iter().find(|l| l.len() != order) {
        return Err(ControlError::Dimension {
            what: "gain (T/m)·L",
            expected: order,
            got: bad.len(),
        });
    }
    // (15), and T·v from the gains T·K so it costs no extra level.
    let v = feedback(z_hat, z_ref, v_ref, &g.k)?;
    let t_v = feedback(z_hat, z_ref, &(v_ref.clone() * t), &g.t_k)?;
    // κ₁ = T·(A ẑ + B v + L (y − ẑ₀)), i.e. T times (14).
    let innovation = y.clone() - &z_hat[0];
    let kappa = shift_and_inject(z_hat, t, Some(t_v), &g.t_l, &innovation);
    // Horner: acc ← κ₁ + (T/m)(A − LC) acc, m = p, …, 2.
    let mut acc = kappa.clone();
    for (m, l) in g.horner_l.iter().enumerate().rev() {
        let minus_first = -acc[0].clone();
        let drift = shift_and_inject(&acc, t / (m + 2) as f64, None, l, &minus_first);
        acc = kappa.iter().zip(drift).map(|(k, d)| d + k).collect();
    }
    let next = z_hat.iter().zip(acc).map(|(z, a)| a + z).collect();
    Ok((next, v))
}

/// The gains of every chain for one sample of one integrator.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudGains<G> {
    /// Layout of the stacked state.
    pub chains: Chains,
    /// One entry per chain.
    pub per_chain: Vec<StepGains<G>>,
}

/// What one sample returns: the next estimate and the flat input to apply.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample<S> {
    /// ẑ at the next sample, stacked.
    pub z_hat: Vec<S>,
    /// The flat input v (one per chain), held over this sample.
    pub v: Vec<S>,
}

impl CloudGains<f64> {
    /// Step gains of every chain from the design-time gains.
    pub fn design(
        chains: &Chains,
        gains: &Gains<f64>,
        step: f64,
        integrator: Integrator,
    ) -> Result<Self, ControlError> {
        if gains.chains.len() != chains.count() {
            return Err(ControlError::Dimension {
                what: "gains (one per chain)",
                expected: chains.count(),
                got: gains.chains.len(),
            });
        }
        let per_chain = gains
            .chains
            .iter()
            .map(|g| StepGains::design(g, step, integrator))
            .collect::<Result<_, _>>()?;
        Ok(CloudGains {
            chains: chains.clone(),
            per_chain,
        })
    }
}

impl<G> CloudGains<G> {
    /// The same gains with every entry converted (e.g. encrypted by the plant).
    pub fn map<H>(&self, mut f: impl FnMut(&G) -> H) -> CloudGains<H> {
        CloudGains {
            chains: self.chains.clone(),
            per_chain: self.per_chain.iter().map(|g| g.map(&mut f)).collect(),
        }
    }

    /// One sample of every chain: ẑ, z_ref stacked; y, v_ref one per chain.
    pub fn sample<S: Scalar>(
        &self,
        z_hat: &[S],
        y: &[S],
        z_ref: &[S],
        v_ref: &[S],
    ) -> Result<Sample<S>, ControlError>
    where
        G: Gain<S>,
    {
        let z_hats = self.chains.split(z_hat)?;
        let z_refs = self.chains.split(z_ref)?;
        let p = self.chains.count();
        for (what, len) in [
            ("measurements y", y.len()),
            ("references v_ref", v_ref.len()),
            ("step gains", self.per_chain.len()),
        ] {
            if len != p {
                return Err(ControlError::Dimension {
                    what,
                    expected: p,
                    got: len,
                });
            }
        }
        let mut out = Sample {
            z_hat: Vec::with_capacity(z_hat.len()),
            v: Vec::with_capacity(p),
        };
        for i in 0..p {
            let (next, v) =
                chain_sample(&self.per_chain[i], z_hats[i], &y[i], z_refs[i], &v_ref[i])?;
            out.z_hat.extend(next);
            out.v.push(v);
        }
        Ok(out)
    }
}
