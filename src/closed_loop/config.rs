//! What a closed-loop run needs: system-independent options with the
//! paper's defaults.

use super::layout::Packing;
use crate::control::{ChainPoles, Integrator, real_poles};
use crate::flat::Reference;
use crate::scalar::Decryption;

/// How the observer starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ObserverInit {
    /// ẑ(0) = (z(0), 0, …): the first measurement, zero derivatives (default).
    Measured,
    /// ẑ(0) = 0, as in the paper (hits v = 0 for the unicycle).
    Zero,
}

/// How fast the loop runs against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Pace {
    /// Each sample as soon as the last one is done (benchmarks, simulations).
    #[default]
    Asap,
    /// One sample per period of wall-clock time; the period is each reply's
    /// deadline, and a sample without a reply by then runs on the fallback
    /// input.
    Realtime,
}

/// Options of one run; every mode of the run shares them.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// Simulated time, seconds.
    pub horizon: f64,
    /// Sample period T, seconds.
    pub period: f64,
    /// Scheme integrating the observer over a sample on the cloud.
    pub integrator: Integrator,
    /// Observer start.
    pub observer_init: ObserverInit,
    /// Flat-output reference.
    pub reference: Reference,
    /// Initial plant state (the system's default when `None`).
    pub initial_state: Option<Vec<f64>>,
    /// The observer's start ẑ(0), stacked chains (from `observer_init`
    /// when `None`).
    pub initial_estimate: Option<Vec<f64>>,
    /// Gains sent encrypted (the paper) or known in the clear to the cloud.
    pub encrypted_gains: bool,
    /// Fractional bits of the quantized mode.
    pub frac_bits: u32,
    /// Features beyond this magnitude count as a singularity.
    pub feature_limit: f64,
    /// How encrypted runs lay a sample out in ciphertexts (when every chain
    /// has the same order; one value per ciphertext otherwise).
    pub packing: Packing,
    /// How the plant decrypts the cloud's replies (flooded by default).
    pub decryption: Decryption,
    /// Samples as fast as possible, or one per period with deadlines.
    pub pace: Pace,
}

impl Default for LoopConfig {
    /// The paper's Section IV, sampled at 10 ms.
    fn default() -> Self {
        LoopConfig {
            horizon: 15.0,
            period: 0.01,
            integrator: Integrator::Euler,
            observer_init: ObserverInit::Measured,
            reference: Reference::paper_circle(),
            initial_state: None,
            initial_estimate: None,
            encrypted_gains: true,
            frac_bits: 24,
            feature_limit: 1e6,
            packing: Packing::default(),
            decryption: Decryption::default(),
            pace: Pace::default(),
        }
    }
}

/// The longest stretch a run is planned over, seconds: the noise
/// prediction and the certificate of a longer (or endless) run cover its
/// first minute, which must visit the magnitudes of the whole run (the
/// built-in references are periodic or come to rest well within it).
pub const PLANNED_HORIZON_LIMIT: f64 = 60.0;

impl LoopConfig {
    /// Number of samples over the horizon (`usize::MAX` for an endless run:
    /// it stops on a signal).
    pub fn steps(&self) -> usize {
        (self.horizon / self.period).round() as usize
    }

    /// Whether the run goes on until stopped (`--horizon inf`).
    pub fn is_endless(&self) -> bool {
        self.horizon == f64::INFINITY
    }

    /// Whether the run is longer than it is planned over (see
    /// [`PLANNED_HORIZON_LIMIT`]); its memory then holds a thinned subset
    /// of its rows.
    pub fn is_long(&self) -> bool {
        self.horizon > PLANNED_HORIZON_LIMIT
    }

    /// The stretch the plan predicts and certifies: the horizon, at most
    /// [`PLANNED_HORIZON_LIMIT`].
    pub fn planned_horizon(&self) -> f64 {
        self.horizon.min(PLANNED_HORIZON_LIMIT)
    }

    /// Samples of [`LoopConfig::planned_horizon`].
    pub fn planned_steps(&self) -> usize {
        (self.planned_horizon() / self.period).round() as usize
    }
}

/// Default poles of a chain of order γ: the paper's (−1, −3) feedback and
/// (−4, −6) observer for γ = 2, and evenly spread real poles otherwise.
pub fn default_poles(order: usize) -> ChainPoles {
    let real = |ps: Vec<f64>| real_poles(&ps);
    match order {
        2 => ChainPoles {
            feedback: real(vec![-1.0, -3.0]),
            observer: real(vec![-4.0, -6.0]),
        },
        n => ChainPoles {
            feedback: real((1..=n).map(|i| -(i as f64)).collect()),
            observer: real((1..=n).map(|i| -3.0 - i as f64).collect()),
        },
    }
}
