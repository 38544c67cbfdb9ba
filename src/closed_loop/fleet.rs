//! Fleets: R robots of one system, each with its own reference and initial
//! state, in the lanes of the same ciphertexts (`Layout::fleet`: lane
//! r·p + i holds chain i of robot r). When R exceeds what one set of
//! ciphertexts holds, the robots are dealt into several sets of equal size,
//! each run by the one loop (`run::run_set`) with its own keys, and the sets
//! run in parallel on the worker pool.
//!
//! Robot 0 is the configured loop itself (its reference and initial state),
//! so a fleet of one is the single-robot run. Robot r ≥ 1 follows the
//! configured reference moved, scaled and shifted in time by amounts drawn
//! from the fleet's seed (for the paper's circle: a circle of its own centre,
//! radius and phase), and starts off its reference at t = 0 by a seeded
//! offset in every flat output.

use super::config::LoopConfig;
use super::error::LoopError;
use super::output::record::Selection;
use super::run::initial_state;
use crate::flat::jet::Jet;
use crate::flat::references::Trajectory;
use crate::flat::{FlatError, FlatSystem, Reference};
use std::ops::Range;

/// How many robots, the seed of their variations, and which robots the
/// outputs record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fleet {
    /// Robots R (1: the single-robot loop).
    pub robots: usize,
    /// Seed of every robot's reference and initial state (public: it
    /// decides the experiment, not a key).
    pub seed: u64,
    /// Robots whose rows `trajectory.csv` gets (every robot's states
    /// still enter the report).
    pub record: Selection,
}

/// Robots a fleet records by default: enough to see, few enough that an
/// 8192-robot run writes a few megabytes, not gigabytes.
pub const DEFAULT_RECORDED_ROBOTS: usize = 16;

impl Default for Fleet {
    fn default() -> Self {
        Fleet::new(1, 0)
    }
}

/// How robot r's reference differs from the configured one:
/// z_r(t) = centre + radius · z(t + phase), centre in the first two flat
/// outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    /// Added to the first two flat outputs.
    pub centre: [f64; 2],
    /// Scales every flat output (and so every derivative).
    pub radius: f64,
    /// Time shift in seconds.
    pub phase: f64,
    /// Offsets of the initial flat outputs from the reference at t = 0.
    pub start: [f64; 2],
}

/// splitmix64: a counter-based uniform draw in [0, 1), so robot r's numbers
/// do not depend on how many robots the fleet has.
fn uniform(seed: u64, robot: usize, k: u64) -> f64 {
    let mut z = seed
        .wrapping_add((robot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(k.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl Fleet {
    /// A fleet of `robots` robots varied by `seed`.
    pub fn new(robots: usize, seed: u64) -> Fleet {
        Fleet {
            robots,
            seed,
            record: Selection::First(DEFAULT_RECORDED_ROBOTS),
        }
    }

    /// The recorded robots checked against the fleet.
    pub fn check_record(&self) -> Result<(), LoopError> {
        if let Selection::Robots(r) = &self.record
            && let Some(&bad) = r.iter().find(|&&r| r >= self.robots)
        {
            return Err(LoopError::NoSuchRobot {
                robot: bad,
                robots: self.robots,
            });
        }
        Ok(())
    }

    /// Robot r's variation (`None` for robot 0, the configured loop).
    /// Centres on a square of side 6 m, radii in [1, 2] (no robot slower
    /// than robot 0's circle, whose 1/v features amplify the noise),
    /// phases in [0, 2π) s, starting offsets in [−0.5, 0.5]. (Positions
    /// enter the ciphertexts as they are, and the flooding of a set is
    /// sized by its largest lane: a fleet spread over a larger area would
    /// want each robot in its own frame.)
    pub fn variation(&self, robot: usize) -> Option<Variation> {
        if robot == 0 {
            return None;
        }
        let u = |k| uniform(self.seed, robot, k);
        Some(Variation {
            centre: [6.0 * u(0) - 3.0, 6.0 * u(1) - 3.0],
            radius: 1.0 + u(2),
            phase: std::f64::consts::TAU * u(3),
            start: [u(4) - 0.5, u(5) - 0.5],
        })
    }

    /// Robot r's reference.
    pub fn reference(&self, base: &Reference, robot: usize) -> Reference {
        match self.variation(robot) {
            None => base.clone(),
            Some(v) => Reference::new(Varied {
                base: base.clone(),
                variation: v,
            }),
        }
    }

    /// Robot r's initial plant state: robot 0's is the configured one
    /// ([`initial_state`]); robot r's is Φ of its reference at t = 0 with
    /// the flat outputs moved by its start offsets, or robot 0's where Φ is
    /// singular there (a reference at rest).
    pub fn initial_state<Sys: FlatSystem>(
        &self,
        system: &Sys,
        cfg: &LoopConfig,
        robot: usize,
    ) -> Result<Vec<f64>, LoopError> {
        let own = initial_state(system, cfg)?;
        let Some(v) = self.variation(robot) else {
            return Ok(own);
        };
        let chains = system.info().chains()?;
        let mut z = self
            .reference(&cfg.reference, robot)
            .sample(0.0, &chains)?
            .z_ref;
        for (i, d) in v.start.iter().enumerate().take(chains.count()) {
            z[chains.range(i).start] += d;
        }
        Ok(system.state(&z).unwrap_or(own))
    }

    /// The robots of each ciphertext set when a set holds at most
    /// `capacity` robots: as few sets as fit, dealt evenly (consecutive
    /// robots).
    pub fn sets(&self, capacity: usize) -> Vec<Range<usize>> {
        let robots = self.robots.max(1);
        let count = robots.div_ceil(capacity.max(1));
        let per = robots.div_ceil(count);
        (0..count)
            .map(|s| s * per..((s + 1) * per).min(robots))
            .filter(|r| !r.is_empty())
            .collect()
    }
}

/// A reference moved, scaled and shifted in time.
#[derive(Debug)]
struct Varied {
    base: Reference,
    variation: Variation,
}

impl Trajectory for Varied {
    fn dim(&self) -> usize {
        self.base.dim()
    }
    fn at(&self, t: &Jet) -> Vec<Jet> {
        let v = &self.variation;
        let shifted = t.clone() + v.phase;
        self.base
            .at(&shifted)
            .into_iter()
            .enumerate()
            .map(|(i, z)| z * v.radius + v.centre.get(i).copied().unwrap_or(0.0))
            .collect()
    }
    fn validate(&self) -> Result<(), FlatError> {
        self.base.validate()
    }
}

/// `f` of every item, the items split over the worker pool (each half
/// possibly on another thread), in order.
pub(crate) fn par_map<T: Send, R: Send>(items: Vec<T>, f: &(impl Fn(T) -> R + Sync)) -> Vec<R> {
    if items.len() <= 1 {
        return items.into_iter().map(f).collect();
    }
    let mut left = items;
    let right = left.split_off(left.len() / 2);
    let (mut a, b) = crate::math::par::join(|| par_map(left, f), || par_map(right, f));
    a.extend(b);
    a
}
