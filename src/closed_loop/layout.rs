//! How one sample crosses the plant/cloud boundary, split at the boundary:
//! the plant's half works on f64 lanes (what to encode, how to read the
//! decoded reply), the cloud's half is one circuit generic over the scalar.
//! In process the loop encodes the lanes with its `Domain` and calls the
//! cloud's half directly; over a network the same lanes are encrypted, sent,
//! and the cloud runs the same half on the ciphertexts it receives.
//!
//! [`Layout::PerValue`]: every scalar is one value, and the cloud runs the
//! observer/feedback on each chain and the system's own cloud polynomial —
//! the layout every scalar type supports.
//!
//! [`Layout::Packed`]: CKKS slots carry the chains (lane i = flat output i;
//! every chain has the same order), so one ciphertext operation advances
//! every chain: to the cloud the chains are one chain whose values are lane
//! vectors, and the same generic `chain_sample` runs once. The cloud
//! polynomial, affine in v for every built-in system (u = M(features)·v + d),
//! becomes one lane-wise product R ⊙ v: the chains are tiled once per cloud
//! output (lane j·p + i holds chain i for output j, so v arrives tiled too)
//! and R holds row Mⱼ in block j. The plant sums each block after decryption;
//! it finds M and d by probing the system's polynomial in the clear. Each
//! lane is one multiplication, exactly as the per-value polynomial
//! multiplies each term, so the `Bound` prediction of the per-value layout
//! covers this one too.

use super::cloud::{CloudError, Downlink, Uplink};
use super::error::LoopError;
use crate::control::{Chains, CloudGains, ControlError, Gain, StepGains};
use crate::flat::{FlatError, FlatSystem};
use crate::scalar::{DomainError, Scalar};

/// Why a sample's exchange failed.
#[derive(Debug)]
pub enum ExchangeError {
    /// Encoding, evaluation or decoding.
    Domain(DomainError),
    /// Gains or dimensions.
    Control(ControlError),
    /// The cloud polynomial.
    Flat(FlatError),
    /// The session with a remote cloud.
    Session(Box<super::session::SessionError>),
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

/// Lanes of one value each, per field of the uplink.
pub type Lanes = Vec<Vec<f64>>;

/// A sample's own values as lanes, and what the plant keeps to read the reply.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleLanes {
    /// ẑ.
    pub z_hat: Lanes,
    /// y.
    pub y: Lanes,
    /// The features (per value), or the rows R of the affine cloud
    /// polynomial (packed).
    pub features: Lanes,
    /// The affine offset d of the cloud polynomial (packed; empty otherwise).
    pub offset: Vec<f64>,
}

/// Where a sample's values sit in the values that cross the boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One value per scalar.
    PerValue,
    /// Chains in lanes, tiled once per cloud output.
    Packed {
        /// Number of chains p.
        chains: usize,
        /// Their common order γ.
        order: usize,
        /// Copies of the chains side by side, one per cloud output.
        blocks: usize,
    },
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

/// `lanes` repeated `blocks` times (the lanes of a packed value).
pub fn tile(lanes: &[f64], blocks: usize) -> Vec<f64> {
    lanes.repeat(blocks.max(1))
}

impl Layout {
    /// The layout of values of `lanes` lanes for chains of `orders` and a
    /// cloud polynomial of `blocks` outputs: one lane is one value per
    /// scalar, more must be one per chain and output.
    pub fn new(orders: &[usize], blocks: usize, lanes: usize) -> Result<Layout, LoopError> {
        let blocks = blocks.max(1);
        if lanes <= 1 {
            return Ok(Layout::PerValue);
        }
        if !(packable(orders) && lanes == orders.len() * blocks) {
            return Err(LoopError::Packing {
                lanes,
                blocks,
                orders: orders.to_vec(),
            });
        }
        Ok(Layout::Packed {
            chains: orders.len(),
            order: orders[0],
            blocks,
        })
    }

    /// Lanes per value.
    pub fn lanes(&self) -> usize {
        match *self {
            Layout::PerValue => 1,
            Layout::Packed { chains, blocks, .. } => chains * blocks,
        }
    }

    fn tile(&self, lanes: &[f64]) -> Vec<f64> {
        match *self {
            Layout::PerValue => lanes.to_vec(),
            Layout::Packed { blocks, .. } => tile(lanes, blocks),
        }
    }

    /// The gains the cloud runs with, as lanes of one value each (the plant
    /// encodes and sends them once): per chain for one value per scalar; one
    /// chain of lane vectors, entry e holding every chain's e-th gain, when
    /// packed.
    pub fn gain_lanes(&self, design: &CloudGains<f64>) -> Result<CloudGains<Vec<f64>>, LoopError> {
        match *self {
            Layout::PerValue => Ok(design.map(|&g| vec![g])),
            Layout::Packed { order, .. } => {
                let packed =
                    pack_gains(design, |lanes| self.tile(lanes)).ok_or(LoopError::NoChains)?;
                Ok(CloudGains {
                    chains: Chains::new(&[order])?,
                    per_chain: vec![packed],
                })
            }
        }
    }

    /// The gains when the cloud knows them in the clear. Plain gains
    /// multiply every lane alike, so packed chains must share them.
    pub fn clear_gains(&self, design: &CloudGains<f64>) -> Result<CloudGains<f64>, LoopError> {
        match *self {
            Layout::PerValue => Ok(design.clone()),
            Layout::Packed { order, .. } => {
                let first = design.per_chain.first().ok_or(LoopError::NoChains)?;
                if design.per_chain.iter().any(|g| g != first) {
                    return Err(LoopError::UnevenClearGains);
                }
                Ok(CloudGains {
                    chains: Chains::new(&[order])?,
                    per_chain: vec![first.clone()],
                })
            }
        }
    }

    /// Plant: the lanes of a sample's reference z_ref (stacked), v_ref.
    pub fn reference_lanes(&self, z_ref: &[f64], v_ref: &[f64]) -> (Lanes, Lanes) {
        match *self {
            Layout::PerValue => (each(z_ref), each(v_ref)),
            Layout::Packed { chains, order, .. } => (
                by_derivative(z_ref, chains, order)
                    .iter()
                    .map(|l| self.tile(l))
                    .collect(),
                vec![self.tile(v_ref)],
            ),
        }
    }

    /// Plant: the lanes of a sample's own values.
    pub fn sample_lanes<Sys: FlatSystem>(
        &self,
        system: &Sys,
        s: &SampleIn<'_>,
    ) -> Result<SampleLanes, ExchangeError> {
        match *self {
            Layout::PerValue => Ok(SampleLanes {
                z_hat: each(s.z_hat),
                y: each(s.y),
                features: each(s.features),
                offset: Vec::new(),
            }),
            Layout::Packed {
                chains,
                order,
                blocks,
            } => {
                let (m, offset) = affine_form(system, s.features, chains)?;
                if m.len() != blocks {
                    return Err(ExchangeError::Control(ControlError::Dimension {
                        what: "cloud outputs (blocks of lanes)",
                        expected: blocks,
                        got: m.len(),
                    }));
                }
                let z_hat = by_derivative(s.z_hat, chains, order)
                    .iter()
                    .map(|l| self.tile(l))
                    .collect();
                Ok(SampleLanes {
                    z_hat,
                    y: vec![self.tile(s.y)],
                    features: vec![m.concat()],
                    offset,
                })
            }
        }
    }

    /// Cloud: one sample of observer, feedback and cloud polynomial on the
    /// values of the uplink, in any scalar, holding no secret.
    pub fn cloud<Sys: FlatSystem, S: Scalar, G: Gain<S>>(
        &self,
        system: &Sys,
        gains: &CloudGains<G>,
        up: &Uplink<S>,
    ) -> Result<Downlink<S>, CloudError> {
        let sample = gains
            .sample(&up.z_hat, &up.y, &up.z_ref, &up.v_ref)
            .map_err(CloudError::Control)?;
        let input = match self {
            Layout::PerValue => system
                .cloud_input(&up.features, &sample.v)
                .map_err(CloudError::Flat)?,
            // R ⊙ v is not multiplied again: it leaves as it is formed (for
            // ciphertexts a degree-3 tensor, no key switch on the cloud).
            Layout::Packed { .. } => match (up.features.first(), sample.v.first()) {
                (Some(rows), Some(v)) => vec![rows.mul_output(v)],
                _ => {
                    return Err(CloudError::Control(ControlError::Dimension {
                        what: "packed rows and flat inputs",
                        expected: 1,
                        got: 0,
                    }));
                }
            },
        };
        Ok(Downlink {
            z_hat: sample.z_hat,
            input,
        })
    }

    /// Plant: the decoded reply as (ẑ at the next sample, cloud outputs).
    pub fn read(
        &self,
        down: &Downlink<Vec<f64>>,
        offset: Vec<f64>,
    ) -> Result<(Vec<f64>, Vec<f64>), ExchangeError> {
        let first = |values: &[Vec<f64>]| -> Result<Vec<f64>, ExchangeError> {
            values
                .iter()
                .map(|l| {
                    l.first().copied().ok_or({
                        ExchangeError::Domain(DomainError::Lanes {
                            domain: "reply",
                            expected: 1,
                            got: 0,
                        })
                    })
                })
                .collect()
        };
        match *self {
            Layout::PerValue => Ok((first(&down.z_hat)?, first(&down.input)?)),
            Layout::Packed { chains, order, .. } => {
                let mut stacked = vec![0.0; chains * order];
                for (k, lanes) in down.z_hat.iter().enumerate().take(order) {
                    for (i, x) in lanes.iter().take(chains).enumerate() {
                        stacked[i * order + k] = *x;
                    }
                }
                let mut outputs = offset;
                for lanes in &down.input {
                    for (out, block) in outputs.iter_mut().zip(lanes.chunks(chains)) {
                        *out += block.iter().sum::<f64>();
                    }
                }
                Ok((stacked, outputs))
            }
        }
    }
}

fn each(xs: &[f64]) -> Lanes {
    xs.iter().map(|&x| vec![x]).collect()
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
