//! How one sample crosses the plant/cloud boundary: which values travel and
//! what each lane of them holds. Split at the boundary: the plant's half
//! ([`plant`]) works on f64 lanes (what to encode, how to read the decoded
//! reply), the cloud's half ([`cloud`]) is one circuit generic over the
//! scalar. In process the loop encodes the lanes with its `Domain` and calls
//! the cloud's half directly; over a network the same lanes are encrypted,
//! sent, and the cloud runs the same half on the ciphertexts it receives.
//!
//! Three layouts, one circuit (`chain_sample` through `CloudGains::sample`):
//!
//! - [`Layout::PerValue`]: every scalar is one value; the cloud runs the
//!   observer/feedback on each chain and the system's own cloud polynomial.
//!   What every scalar type supports (and the clear and quantized runs use).
//! - [`Layout::Packed`]: one value per *field* of the sample (ẑ's k-th
//!   derivatives, y, z_ref's, v_ref, the rows R), its lanes holding every
//!   chain: to the cloud the chains are one chain whose values are lane
//!   vectors. The cloud polynomial, affine in v for every built-in system
//!   (u = M(features)·v + d), becomes one lane-wise product R ⊙ v: the chains
//!   are tiled once per cloud output (lane j·p + i holds chain i for output
//!   j) and R holds row Mⱼ in block j; the plant sums each block after
//!   decryption and adds d. It finds M and d by probing the system's
//!   polynomial in the clear.
//! - [`Layout::Regions`]: one value up and one down per sample, the
//!   traffic floor. With held inputs a sample is linear in its inputs
//!   (ẑ, y, z_ref, v_ref), so the plant reads that map off `chain_sample`
//!   once, at plan time, in the clear (as it reads the affine form of the
//!   cloud polynomial), and sends its coefficients encrypted at setup as
//!   one value C. Every output of every chain (ẑ's values, then chain i's
//!   share Σ_f Mⱼᵢ·c_f·x_f of cloud output j, M folded in by the plant,
//!   which knows its features) owns a group of lanes, one per input of the
//!   chain; a sample's value X holds the inputs (x, or Mⱼᵢ·x). The cloud
//!   forms C ⊙ X — one product, depth 1 whatever the integrator, no
//!   rotation, no key switch — and returns it; the plant sums each group
//!   after decryption (and the chains' shares of a cloud output, plus d).
//!   Summing on the cloud instead would take log₂ of a group's width
//!   rotations and make each decrypted lane carry the whole group's error,
//!   which the flooding then multiplies: the plant's sum of independently
//!   flooded lanes is both faster and more precise.
//!
//! A fleet (`Layout::Packed` with `robots` > 1) is more lanes: robot r's
//! lanes are the one-robot lanes shifted by r times a robot's stride, so
//! lane r·p + i holds chain i of robot r (one block: the cloud returns v
//! and each robot's plant forms its cloud outputs u = M·v + d itself,
//! [`Outputs::Plant`], so a robot takes p lanes and R robots need no
//! rows on the uplink). The cloud's half is the same lane-wise circuit;
//! the plant's half lays each robot out as for one robot and joins them
//! ([`Layout::join`], [`Layout::split`]).
//!
//! Each lane is one multiplication, exactly as the per-value polynomial
//! multiplies each term, so the `Bound` prediction of the per-value layout
//! covers the packed one; the regions layout runs through `Bound` itself,
//! and the plant's sums of decrypted lanes are charged in the prediction
//! (`Layout::reply_terms`).

pub mod cloud;
pub mod linear;
pub mod plant;

pub use linear::LayoutGains;
pub use plant::{ExchangeError, Lanes, SampleIn, SampleLanes, pack_gains, tile};

use super::error::LoopError;
use serde::{Deserialize, Serialize};

/// Where a sample's values sit in the values that cross the boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Layout {
    /// One value per scalar.
    PerValue,
    /// One value per field, chains in lanes, tiled once per cloud output
    /// (once when the plant forms the outputs), robots side by side.
    Packed {
        /// Number of chains p.
        chains: usize,
        /// Their common order γ.
        order: usize,
        /// Copies of the chains side by side, one per cloud output.
        blocks: usize,
        /// Robots side by side in every value (lane r·p·blocks + j·p + i).
        #[serde(default = "one_robot")]
        robots: usize,
        /// Who forms the cloud outputs from v.
        #[serde(default)]
        outputs: Outputs,
    },
    /// A sample's linear map as one product, summed by the plant.
    Regions {
        /// Number of chains p.
        chains: usize,
        /// Their common order γ.
        order: usize,
        /// Copies of the chains side by side, one per cloud output.
        blocks: usize,
    },
}

fn one_robot() -> usize {
    1
}

/// Who forms a packed sample's cloud outputs u = M(features)·v + d.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Outputs {
    /// The cloud: one product R ⊙ v with the rows M the plant sends.
    #[default]
    Cloud,
    /// The plant, from the decrypted v (fleets: no rows on the uplink, one
    /// block of lanes per robot, and the reply relinearized so it can be
    /// trimmed).
    Plant,
}

/// What an encrypted run (and its dry run) asks of the layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Packing {
    /// One ciphertext per scalar.
    PerValue,
    /// One ciphertext per field of the sample, the chains in its lanes.
    Lanes,
    /// One ciphertext per sample each way (the default): the sample's
    /// linear map, a group of lanes per output (encrypted gains only).
    #[default]
    Regions,
}

/// Whether every chain has the same order, so chains can share ciphertexts.
pub fn packable(orders: &[usize]) -> bool {
    !orders.is_empty() && orders.windows(2).all(|w| w[0] == w[1])
}

/// Lanes of a packed field: chains × blocks, of the chains' common order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Geometry {
    /// Lanes of one field (chains × blocks).
    pub width: usize,
    /// The chains' common order γ.
    pub order: usize,
}

impl Geometry {
    /// The geometry of `chains` chains of order `order`, tiled `blocks` times.
    pub fn new(chains: usize, order: usize, blocks: usize) -> Geometry {
        Geometry {
            width: chains * blocks,
            order,
        }
    }
}

/// The lane groups of the regions layout: one per output of every chain
/// (ẑ's p·γ values, stacked, then chain i's share of cloud output j at
/// p·γ + j·p + i), one lane per input of a chain each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Groups {
    /// Chains p.
    pub chains: usize,
    /// Their common order γ.
    pub order: usize,
    /// Cloud outputs.
    pub blocks: usize,
}

impl Groups {
    /// Inputs of one chain's sample: ẑ's γ values, y, z_ref's γ, v_ref.
    pub fn inputs(&self) -> usize {
        2 * self.order + 2
    }
    /// Lanes per group: a chain's inputs.
    pub fn width(&self) -> usize {
        self.inputs()
    }
    /// Groups: ẑ's values and every chain's share of every cloud output.
    pub fn outputs(&self) -> usize {
        self.chains * (self.order + self.blocks)
    }
    /// Lanes every value of the layout carries.
    pub fn lanes(&self) -> usize {
        self.outputs() * self.width()
    }
}

impl Layout {
    /// The layout `packing` asks for, for chains of `orders` and a cloud
    /// polynomial of `blocks` outputs: per value when the chains cannot
    /// share ciphertexts (different orders) or it is asked for; one value
    /// per field instead of regions when the gains are public (plain
    /// constants multiply every lane alike, and the regions' coefficients
    /// differ per lane).
    pub fn choose(
        packing: Packing,
        orders: &[usize],
        blocks: usize,
        encrypted_gains: bool,
    ) -> Layout {
        let blocks = blocks.max(1);
        if !packable(orders) {
            return Layout::PerValue;
        }
        let (chains, order) = (orders.len(), orders[0]);
        match packing {
            Packing::PerValue => Layout::PerValue,
            Packing::Lanes => Layout::packed(chains, order, blocks),
            Packing::Regions if !encrypted_gains => Layout::packed(chains, order, blocks),
            Packing::Regions => Layout::Regions {
                chains,
                order,
                blocks,
            },
        }
    }

    /// One robot's chains in lanes, the cloud forming the outputs.
    fn packed(chains: usize, order: usize, blocks: usize) -> Layout {
        Layout::Packed {
            chains,
            order,
            blocks,
            robots: 1,
            outputs: Outputs::Cloud,
        }
    }

    /// The layout of a fleet of robots with chains of `orders`: lane
    /// r·p + i holds chain i of robot r, `robots` robots per value (one
    /// to start with: the planner sets the count once the ring is known,
    /// [`Layout::with_robots`]); `None` when the chains differ in order.
    pub fn fleet(orders: &[usize]) -> Option<Layout> {
        packable(orders).then(|| Layout::Packed {
            chains: orders.len(),
            order: orders[0],
            blocks: 1,
            robots: 1,
            outputs: Outputs::Plant,
        })
    }

    /// The same layout with `robots` robots per value (packed layouts only).
    pub fn with_robots(self, robots: usize) -> Layout {
        match self {
            Layout::Packed {
                chains,
                order,
                blocks,
                outputs,
                ..
            } => Layout::Packed {
                chains,
                order,
                blocks,
                robots: robots.max(1),
                outputs,
            },
            other => other,
        }
    }

    /// Robots side by side in every value (1 unless a fleet).
    pub fn robots(&self) -> usize {
        match *self {
            Layout::Packed { robots, .. } => robots,
            _ => 1,
        }
    }

    /// Lanes one robot takes in every value.
    pub fn robot_lanes(&self) -> usize {
        self.lanes() / self.robots()
    }

    /// Whether the plant forms the cloud outputs from a returned v.
    pub fn plant_outputs(&self) -> bool {
        matches!(
            self,
            Layout::Packed {
                outputs: Outputs::Plant,
                ..
            }
        )
    }

    /// This layout checked against chains of `orders` and `blocks` cloud
    /// outputs (a layout received from elsewhere, e.g. a public plan).
    pub fn check(self, orders: &[usize], blocks: usize) -> Result<Layout, LoopError> {
        let fits = match self {
            Layout::PerValue => true,
            Layout::Packed {
                chains,
                order,
                blocks: b,
                robots,
                outputs,
            } => {
                let b_ok = match outputs {
                    Outputs::Cloud => b == blocks.max(1),
                    Outputs::Plant => b == 1,
                };
                packable(orders)
                    && chains == orders.len()
                    && order == orders[0]
                    && robots >= 1
                    && b_ok
            }
            Layout::Regions {
                chains,
                order,
                blocks: b,
            } => {
                packable(orders)
                    && chains == orders.len()
                    && order == orders[0]
                    && b == blocks.max(1)
            }
        };
        if fits {
            Ok(self)
        } else {
            Err(LoopError::Packing {
                layout: self,
                blocks,
                orders: orders.to_vec(),
            })
        }
    }

    /// The packed geometry (chains per field, order), `None` per value.
    pub(crate) fn geometry(&self) -> Option<Geometry> {
        match *self {
            Layout::PerValue => None,
            Layout::Packed {
                chains,
                order,
                blocks,
                robots,
                ..
            } => Some(Geometry::new(chains * robots, order, blocks)),
            Layout::Regions {
                chains,
                order,
                blocks,
            } => Some(Geometry::new(chains, order, blocks)),
        }
    }

    /// The regions layout's lane groups, `None` for the others.
    pub(crate) fn groups(&self) -> Option<Groups> {
        match *self {
            Layout::Regions {
                chains,
                order,
                blocks,
            } => Some(Groups {
                chains,
                order,
                blocks,
            }),
            _ => None,
        }
    }

    /// Lanes per value (1: one value per scalar).
    pub fn lanes(&self) -> usize {
        match (self.groups(), self.geometry()) {
            (Some(g), _) => g.lanes(),
            (None, Some(g)) => g.width,
            _ => 1,
        }
    }

    /// Decrypted lanes the plant adds into one output value (the most of
    /// any output): what the prediction charges for a value read off a
    /// reply, each lane with its own flooding.
    pub fn reply_terms(&self) -> usize {
        self.groups().map_or(1, |g| g.width() * g.chains)
    }

    /// Values one sample sends, as (encoded ahead: the reference; with the
    /// sample), for chains of `orders` and `features` plant features.
    pub fn uplink_values(&self, orders: &[usize], features: usize) -> (usize, usize) {
        let (n, p) = (orders.iter().sum::<usize>(), orders.len());
        match *self {
            Layout::PerValue => (n + p, n + p + features),
            Layout::Packed {
                order,
                outputs: Outputs::Plant,
                ..
            } => (order + 1, order + 1),
            Layout::Packed { order, .. } => (order + 1, order + 2),
            Layout::Regions { .. } => (0, 1),
        }
    }

    /// Values one reply carries (each one decryption), for `z_values`
    /// estimate entries and `outputs` cloud outputs.
    pub fn reply_values(&self, z_values: usize, outputs: usize) -> usize {
        match *self {
            Layout::PerValue => z_values + outputs,
            Layout::Packed { order, .. } => order + 1,
            Layout::Regions { .. } => 1,
        }
    }
}

/// Where values sit in ciphertexts: part of the public plan.
impl crate::ckks::public::sealed::Sealed for Layout {}
impl crate::ckks::CloudHeld for Layout {}
