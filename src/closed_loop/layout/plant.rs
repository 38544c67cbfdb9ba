//! The plant's half of a layout, on f64 lanes: the gains' lanes (encoded
//! once), the lanes of each sample's values, and the reading of a decoded
//! reply.

use super::{Layout, LayoutGains};
use crate::closed_loop::cloud::CloudError;
use crate::closed_loop::error::LoopError;
use crate::control::{Chains, CloudGains, ControlError, StepGains};
use crate::flat::{FlatError, FlatSystem};
use crate::scalar::DomainError;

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
    Session(Box<crate::closed_loop::session::SessionError>),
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
    /// The sample's reference z_ref (stacked), for layouts that carry it
    /// with the sample.
    pub z_ref: &'a [f64],
    /// The sample's reference flat inputs v_ref.
    pub v_ref: &'a [f64],
}

/// Lanes of values, one entry per value.
pub type Lanes = Vec<Vec<f64>>;

/// The lanes of a sample's values, and what the plant keeps to read the
/// reply.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleLanes {
    /// One entry per value sent with the sample, in the layout's order.
    pub values: Lanes,
    /// Added to the cloud outputs read from the reply: the affine offset d
    /// of the cloud polynomial when packed, zeros per value (one per cloud
    /// output).
    pub offset: Vec<f64>,
    /// The rows M of the affine cloud polynomial, one per cloud output,
    /// when the plant forms u = M·v + d from the returned v (fleets);
    /// empty otherwise.
    pub rows: Vec<Vec<f64>>,
}

fn dimension(what: &'static str, expected: usize, got: usize) -> ExchangeError {
    ExchangeError::Control(ControlError::Dimension {
        what,
        expected,
        got,
    })
}

/// `lanes` repeated `blocks` times (the lanes of a packed field).
pub fn tile(lanes: &[f64], blocks: usize) -> Vec<f64> {
    lanes.repeat(blocks.max(1))
}

impl Layout {
    fn blocks(&self) -> usize {
        match *self {
            Layout::PerValue => 1,
            Layout::Packed { blocks, .. } | Layout::Regions { blocks, .. } => blocks,
        }
    }

    /// Chains of one robot.
    fn chains(&self) -> usize {
        match *self {
            Layout::PerValue => 1,
            Layout::Packed { chains, .. } | Layout::Regions { chains, .. } => chains,
        }
    }

    /// Plant: the values of a set of robots from each robot's own lanes (as
    /// laid out for one robot), robot r's in lanes r·w.. of every value (w
    /// = [`Layout::robot_lanes`]); a robot given as `None` (stopped) and the
    /// set's unused robots hold zeros. `None` when no robot has lanes.
    pub fn join(&self, robots: &[Option<&Lanes>]) -> Option<Lanes> {
        let first = robots.iter().flatten().next()?;
        let w = self.robot_lanes();
        let mut joined = vec![vec![0.0; self.lanes()]; first.len()];
        for (r, lanes) in robots.iter().enumerate().take(self.robots()) {
            let Some(lanes) = lanes else { continue };
            for (value, own) in joined.iter_mut().zip(lanes.iter()) {
                let n = own.len().min(w);
                value[r * w..r * w + n].copy_from_slice(&own[..n]);
            }
        }
        Some(joined)
    }

    /// Plant: robot r's lanes of every value of a decoded reply (the
    /// inverse of [`Layout::join`]), for the set's first `robots` robots.
    pub fn split(&self, reply: &[Vec<f64>], robots: usize) -> Vec<Lanes> {
        let w = self.robot_lanes();
        (0..robots)
            .map(|r| {
                reply
                    .iter()
                    .map(|v| v.get(r * w..(r + 1) * w).unwrap_or(&[]).to_vec())
                    .collect()
            })
            .collect()
    }

    /// The gains the cloud runs with, as lanes of one value each (the plant
    /// encodes and sends them once): per chain for one value per scalar; one
    /// chain of lane vectors, entry e holding every chain's e-th gain, when
    /// packed; the sample map's coefficients in regions.
    pub fn gain_lanes(&self, design: &CloudGains<f64>) -> Result<LayoutGains<Vec<f64>>, LoopError> {
        if let Some(g) = self.groups() {
            return Ok(LayoutGains::Map(g.coefficient_lanes(design)?));
        }
        match self.geometry() {
            None => Ok(LayoutGains::Step(design.map(|&g| vec![g]))),
            Some(g) => {
                let robots = self.robots();
                let packed = pack_gains(design, |lanes| tile(&tile(lanes, self.blocks()), robots))
                    .ok_or(LoopError::NoChains)?;
                Ok(LayoutGains::Step(CloudGains {
                    chains: Chains::new(&[g.order])?,
                    per_chain: vec![packed],
                }))
            }
        }
    }

    /// The gains when the cloud knows them in the clear. Plain gains
    /// multiply every lane alike, so packed chains must share them, and the
    /// regions layout (whose coefficients differ per lane) takes none.
    pub fn clear_gains(&self, design: &CloudGains<f64>) -> Result<LayoutGains<f64>, LoopError> {
        if self.groups().is_some() {
            return Err(LoopError::ClearGainsInRegions);
        }
        match self.geometry() {
            None => Ok(LayoutGains::Step(design.clone())),
            Some(g) => {
                let first = design.per_chain.first().ok_or(LoopError::NoChains)?;
                if design.per_chain.iter().any(|c| c != first) {
                    return Err(LoopError::UnevenClearGains);
                }
                Ok(LayoutGains::Step(CloudGains {
                    chains: Chains::new(&[g.order])?,
                    per_chain: vec![first.clone()],
                }))
            }
        }
    }

    /// Plant: the lanes of a sample's reference z_ref (stacked) and v_ref,
    /// for the values encoded ahead of the sample (none when the layout
    /// carries the reference inside the sample's value).
    pub fn reference_lanes(&self, z_ref: &[f64], v_ref: &[f64]) -> Lanes {
        match (self, self.geometry()) {
            (Layout::PerValue, _) => each(z_ref).into_iter().chain(each(v_ref)).collect(),
            (Layout::Packed { chains, .. }, Some(g)) => {
                let mut lanes = self.by_derivative(z_ref, *chains, g.order);
                lanes.push(tile(v_ref, self.blocks()));
                lanes
            }
            _ => Vec::new(),
        }
    }

    /// Stacked chain values regrouped by derivative and tiled: entry k holds
    /// the k-th derivative of every chain, once per block.
    fn by_derivative(&self, stacked: &[f64], chains: usize, order: usize) -> Lanes {
        (0..order)
            .map(|k| {
                let lanes: Vec<f64> = (0..chains).map(|i| stacked[i * order + k]).collect();
                tile(&lanes, self.blocks())
            })
            .collect()
    }

    /// Plant: the lanes of the values a sample sends with it.
    pub fn sample_lanes<Sys: FlatSystem>(
        &self,
        system: &Sys,
        s: &SampleIn<'_>,
    ) -> Result<SampleLanes, ExchangeError> {
        let Some(g) = self.geometry() else {
            // The cloud evaluates the polynomial itself: no offset to add
            // (one zero per cloud output, so the reply can be split).
            return Ok(SampleLanes {
                values: each(s.z_hat)
                    .into_iter()
                    .chain(each(s.y))
                    .chain(each(s.features))
                    .collect(),
                offset: vec![0.0; system.info().cloud_outputs.len()],
                rows: Vec::new(),
            });
        };
        let chains = self.chains();
        let (m, offset) = affine_form(system, s.features, chains)?;
        if !self.plant_outputs() && m.len() != self.blocks() {
            return Err(dimension(
                "cloud outputs (blocks of lanes)",
                self.blocks(),
                m.len(),
            ));
        }
        if let Some(groups) = self.groups() {
            let x = groups.sample_lanes(&m, s.z_hat, s.y, s.z_ref, s.v_ref);
            return Ok(SampleLanes {
                values: vec![x],
                offset,
                rows: Vec::new(),
            });
        }
        let mut fields = self.by_derivative(s.z_hat, chains, g.order);
        fields.push(tile(s.y, self.blocks()));
        if self.plant_outputs() {
            return Ok(SampleLanes {
                values: fields,
                offset,
                rows: m,
            });
        }
        fields.push(m.concat());
        Ok(SampleLanes {
            values: fields,
            offset,
            rows: Vec::new(),
        })
    }

    /// Plant: one robot's decoded reply as (ẑ at the next sample, cloud
    /// outputs), with what the plant kept of its sample (`sent`).
    pub fn read(
        &self,
        reply: &[Vec<f64>],
        sent: &SampleLanes,
    ) -> Result<(Vec<f64>, Vec<f64>), ExchangeError> {
        let offset = sent.offset.clone();
        let lane = |v: &[f64], i: usize| -> Result<f64, ExchangeError> {
            v.get(i)
                .copied()
                .ok_or(ExchangeError::Domain(DomainError::Lanes {
                    domain: "reply",
                    expected: i + 1,
                    got: v.len(),
                }))
        };
        let Some(g) = self.geometry() else {
            // ẑ's values, then the cloud outputs (as many as offsets).
            let mut z = reply
                .iter()
                .map(|v| lane(v, 0))
                .collect::<Result<Vec<f64>, _>>()?;
            if z.len() < offset.len() {
                return Err(dimension("reply values", offset.len(), z.len()));
            }
            let mut outputs = z.split_off(z.len() - offset.len());
            outputs.iter_mut().zip(&offset).for_each(|(u, d)| *u += d);
            return Ok((z, outputs));
        };
        let chains = self.chains();
        let expected = self.reply_values(0, 0);
        if reply.len() != expected {
            return Err(dimension("reply values", expected, reply.len()));
        }
        if let Some(groups) = self.groups() {
            // Group o's lanes sum to its output; cloud output j is the sum
            // of its p chains' shares.
            let sum = |o: usize| -> Result<f64, ExchangeError> {
                let first = groups.output_lane(o);
                (first..first + groups.width())
                    .map(|l| lane(&reply[0], l))
                    .sum()
            };
            let n = chains * g.order;
            let z = (0..n).map(sum).collect::<Result<Vec<f64>, _>>()?;
            let mut outputs = offset;
            for (j, u) in outputs.iter_mut().enumerate() {
                for i in 0..chains {
                    *u += sum(n + j * chains + i)?;
                }
            }
            return Ok((z, outputs));
        }
        // Value k holds ẑ's k-th derivative of every chain, value γ R ⊙ v
        // in blocks of `chains` lanes.
        let mut stacked = vec![0.0; chains * g.order];
        for (k, v) in reply.iter().take(g.order).enumerate() {
            for i in 0..chains {
                stacked[i * g.order + k] = lane(v, i)?;
            }
        }
        let mut outputs = offset;
        if self.plant_outputs() {
            // Value γ holds v: the plant forms u = M·v + d.
            if sent.rows.len() != outputs.len() {
                return Err(dimension(
                    "rows of the cloud polynomial",
                    outputs.len(),
                    sent.rows.len(),
                ));
            }
            for (out, row) in outputs.iter_mut().zip(&sent.rows) {
                for (i, m) in row.iter().enumerate().take(chains) {
                    *out += m * lane(&reply[g.order], i)?;
                }
            }
            return Ok((stacked, outputs));
        }
        for (j, out) in outputs.iter_mut().enumerate() {
            for i in 0..chains {
                *out += lane(&reply[g.order], j * chains + i)?;
            }
        }
        Ok((stacked, outputs))
    }
}

fn each(xs: &[f64]) -> Lanes {
    xs.iter().map(|&x| vec![x]).collect()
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
