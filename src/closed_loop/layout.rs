//! How one sample crosses the plant/cloud boundary.
//!
//! [`PerValue`]: every scalar is one value, and the cloud runs the
//! observer/feedback on each chain and the system's own cloud polynomial —
//! the layout every scalar type supports.
//!
//! [`Packed`]: CKKS slots carry the chains (lane i = flat output i; every
//! chain has the same order), so one ciphertext operation advances every
//! chain. The cloud runs the same generic `chain_sample` once on the packed
//! values. The cloud polynomial, affine in v for every built-in system
//! (u = M(features)·v + d), becomes one lane-wise product R ⊙ v: the chains
//! are tiled once per cloud output (lane j·p + i holds chain i for output
//! j, so v arrives tiled too) and R holds row Mⱼ in block j. The plant sums
//! each block after decryption; it finds M and d by probing the system's
//! polynomial in the clear. Each lane is one multiplication, exactly as the
//! per-value polynomial multiplies each term, so the `Bound` prediction of
//! the per-value layout covers this one too.

use super::cloud::{self, CloudError, Downlink, Uplink};
use crate::control::{CloudGains, ControlError, Gain, StepGains, chain_sample};
use crate::flat::{FlatError, FlatSystem};
use crate::scalar::{Domain, DomainError, Scalar};

/// Why a sample's exchange failed.
#[derive(Debug)]
pub enum ExchangeError {
    /// Encoding, evaluation or decoding.
    Domain(DomainError),
    /// Gains or dimensions.
    Control(ControlError),
    /// The cloud polynomial.
    Flat(FlatError),
}

impl From<DomainError> for ExchangeError {
    fn from(e: DomainError) -> Self {
        ExchangeError::Domain(e)
    }
}

impl From<CloudError> for ExchangeError {
    fn from(e: CloudError) -> Self {
        match e {
            CloudError::Control(c) => ExchangeError::Control(c),
            CloudError::Flat(f) => ExchangeError::Flat(f),
        }
    }
}

/// The plant's values for one sample.
pub struct SampleIn<'a> {
    /// Current estimate ẑ (stacked chains).
    pub z_hat: &'a [f64],
    /// Measured flat outputs.
    pub y: &'a [f64],
    /// Plant-side features.
    pub features: &'a [f64],
}

/// A layout of the values that cross the boundary each sample.
pub trait Layout<D: Domain> {
    /// The encoded reference of a sample (encoded off the critical path).
    type Reference;

    /// Encodes the reference z_ref (stacked), v_ref.
    fn reference(
        &self,
        d: &mut D,
        z_ref: &[f64],
        v_ref: &[f64],
    ) -> Result<Self::Reference, DomainError>;

    /// Encodes, runs the cloud, decodes: (ẑ at the next sample, cloud outputs).
    fn exchange<Sys: FlatSystem>(
        &self,
        system: &Sys,
        d: &mut D,
        reference: Self::Reference,
        sample: SampleIn<'_>,
        inspect: &mut dyn FnMut(&Downlink<D::Value>),
    ) -> Result<(Vec<f64>, Vec<f64>), ExchangeError>;
}

fn encode_each<D: Domain>(d: &mut D, xs: &[f64]) -> Result<Vec<D::Value>, DomainError> {
    xs.iter().map(|&x| d.encode(&[x])).collect()
}

/// One value per scalar.
pub struct PerValue<G> {
    /// The cloud's gains, per chain.
    pub gains: CloudGains<G>,
}

impl<D: Domain, G: Gain<D::Value>> Layout<D> for PerValue<G> {
    type Reference = (Vec<D::Value>, Vec<D::Value>);

    fn reference(
        &self,
        d: &mut D,
        z_ref: &[f64],
        v_ref: &[f64],
    ) -> Result<Self::Reference, DomainError> {
        Ok((encode_each(d, z_ref)?, encode_each(d, v_ref)?))
    }

    fn exchange<Sys: FlatSystem>(
        &self,
        system: &Sys,
        d: &mut D,
        (z_ref, v_ref): Self::Reference,
        s: SampleIn<'_>,
        inspect: &mut dyn FnMut(&Downlink<D::Value>),
    ) -> Result<(Vec<f64>, Vec<f64>), ExchangeError> {
        let up = Uplink {
            z_hat: encode_each(d, s.z_hat)?,
            y: encode_each(d, s.y)?,
            z_ref,
            v_ref,
            features: encode_each(d, s.features)?,
        };
        let down = cloud::step(system, &self.gains, &up)?;
        inspect(&down);
        let mut decode_each = |xs: &[D::Value]| -> Result<Vec<f64>, DomainError> {
            xs.iter().map(|x| d.decode(x).map(|l| l[0])).collect()
        };
        Ok((decode_each(&down.z_hat)?, decode_each(&down.input)?))
    }
}

/// Chains in lanes; gains packed the same way.
pub struct Packed<G> {
    /// One sample's gains, entry e holding every chain's e-th gain in its lanes.
    pub gains: StepGains<G>,
    /// Number of chains p.
    pub chains: usize,
    /// Their common order γ.
    pub order: usize,
    /// Copies of the chains side by side: one per cloud output (lanes = p · blocks).
    pub blocks: usize,
}

impl<G> Packed<G> {
    /// The chains' lanes repeated once per block.
    fn tile(&self, lanes: &[f64]) -> Vec<f64> {
        tile(lanes, self.blocks)
    }
}

/// `lanes` repeated `blocks` times (the lanes of a [`Packed`] value).
pub fn tile(lanes: &[f64], blocks: usize) -> Vec<f64> {
    lanes.repeat(blocks.max(1))
}

/// Whether every chain has the same order, so chains can share ciphertexts.
pub fn packable(orders: &[usize]) -> bool {
    !orders.is_empty() && orders.windows(2).all(|w| w[0] == w[1])
}

/// Lanes an encrypted run (and its dry run) uses for chains of `orders`
/// and a cloud polynomial of `blocks` outputs: one per chain and output when
/// packing is asked for and possible, else one.
pub fn lanes_for(pack_chains: bool, orders: &[usize], blocks: usize) -> usize {
    if pack_chains && packable(orders) {
        orders.len() * blocks.max(1)
    } else {
        1
    }
}

/// Stacked chain values regrouped by derivative: entry k holds the k-th
/// derivative of every chain (its lanes).
fn by_derivative(stacked: &[f64], chains: usize, order: usize) -> Vec<Vec<f64>> {
    (0..order)
        .map(|k| (0..chains).map(|i| stacked[i * order + k]).collect())
        .collect()
}

/// The affine form u = M·v + d of the cloud polynomial at `features`,
/// probed in the clear and checked at a second point.
fn affine_form<Sys: FlatSystem>(
    system: &Sys,
    features: &[f64],
    chains: usize,
) -> Result<(Vec<Vec<f64>>, Vec<f64>), ExchangeError> {
    let eval = |v: &[f64]| system.cloud_input(features, v).map_err(ExchangeError::Flat);
    let d = eval(&vec![0.0; chains])?;
    let mut m = vec![vec![0.0; chains]; d.len()];
    for i in 0..chains {
        let mut e = vec![0.0; chains];
        e[i] = 1.0;
        for (j, u) in eval(&e)?.iter().enumerate() {
            m[j][i] = u - d[j];
        }
    }
    let probe: Vec<f64> = (0..chains).map(|i| 0.5 + i as f64).collect();
    for (j, u) in eval(&probe)?.iter().enumerate() {
        let affine = d[j] + m[j].iter().zip(&probe).map(|(a, b)| a * b).sum::<f64>();
        if (u - affine).abs() > 1e-9 * (1.0 + u.abs()) {
            return Err(ExchangeError::Flat(FlatError::NotAffine { output: j }));
        }
    }
    Ok((m, d))
}

impl<D: Domain, G: Gain<D::Value>> Layout<D> for Packed<G> {
    type Reference = (Vec<D::Value>, D::Value);

    fn reference(
        &self,
        d: &mut D,
        z_ref: &[f64],
        v_ref: &[f64],
    ) -> Result<Self::Reference, DomainError> {
        let z = by_derivative(z_ref, self.chains, self.order)
            .iter()
            .map(|lanes| d.encode(&self.tile(lanes)))
            .collect::<Result<_, _>>()?;
        Ok((z, d.encode(&self.tile(v_ref))?))
    }

    fn exchange<Sys: FlatSystem>(
        &self,
        system: &Sys,
        d: &mut D,
        (z_ref, v_ref): Self::Reference,
        s: SampleIn<'_>,
        inspect: &mut dyn FnMut(&Downlink<D::Value>),
    ) -> Result<(Vec<f64>, Vec<f64>), ExchangeError> {
        let (p, order) = (self.chains, self.order);
        let (m, offset) = affine_form(system, s.features, p)?;
        let z_hat = by_derivative(s.z_hat, p, order)
            .iter()
            .map(|lanes| d.encode(&self.tile(lanes)))
            .collect::<Result<Vec<_>, _>>()?;
        let y = d.encode(&self.tile(s.y))?;
        if m.len() != self.blocks {
            return Err(ExchangeError::Control(ControlError::Dimension {
                what: "cloud outputs (blocks of lanes)",
                expected: self.blocks,
                got: m.len(),
            }));
        }
        let rows = d.encode(&m.concat())?;
        // Cloud: every chain at once, then the lane-wise product R ⊙ v.
        let (next, v) = chain_sample(&self.gains, &z_hat, &y, &z_ref, &v_ref)
            .map_err(ExchangeError::Control)?;
        // R ⊙ v is not multiplied again: it leaves as it is formed (for
        // ciphertexts a degree-3 tensor, no key switch on the cloud).
        let down = Downlink {
            input: vec![rows.mul_output(&v)],
            z_hat: next,
        };
        inspect(&down);
        // Plant: unpack the chains, finish the sums across lanes.
        let mut stacked = vec![0.0; p * order];
        for (k, value) in down.z_hat.iter().enumerate() {
            for (i, x) in d.decode(value)?.iter().take(p).enumerate() {
                stacked[i * order + k] = *x;
            }
        }
        let mut outputs = offset;
        for value in &down.input {
            let lanes = d.decode(value)?;
            for (out, block) in outputs.iter_mut().zip(lanes.chunks(p)) {
                *out += block.iter().sum::<f64>();
            }
        }
        Ok((stacked, outputs))
    }
}

/// The per-chain step gains packed into lanes: entry e of the result holds
/// entry e of every chain's gains, turned into one gain by `encode`.
pub fn pack_gains<G>(
    gains: &CloudGains<f64>,
    mut encode: impl FnMut(&[f64]) -> G,
) -> Option<StepGains<G>> {
    // Each chain's gains as columns (K, T·K, T·L, Horner factors…).
    let columns = |g: &StepGains<f64>| {
        let mut c = vec![g.k.clone(), g.t_k.clone(), g.t_l.clone()];
        c.extend(g.horner_l.iter().cloned());
        c
    };
    let chains: Vec<Vec<Vec<f64>>> = gains.per_chain.iter().map(columns).collect();
    let first = chains.first()?;
    let packed: Vec<Vec<G>> = (0..first.len())
        .map(|c| {
            (0..first[c].len())
                .map(|e| encode(&chains.iter().map(|g| g[c][e]).collect::<Vec<_>>()))
                .collect()
        })
        .collect();
    let mut packed = packed.into_iter();
    Some(StepGains {
        step: gains.per_chain[0].step,
        k: packed.next()?,
        t_k: packed.next()?,
        t_l: packed.next()?,
        horner_l: packed.collect(),
    })
}
