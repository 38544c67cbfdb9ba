//! Why a closed-loop run stopped.

use super::ode::OdeError;
#[cfg(feature = "plots")]
use super::output::plot::PlotError;
use super::output::{record::RecordError, report::ReportError};
use crate::control::ControlError;
use crate::flat::FlatError;
use crate::scalar::DomainError;

/// A failed run. Rows recorded before the failure are still written.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The flatness maps are singular at the current estimate (e.g. v = 0 in
    /// eq. (30) for the unicycle): the input map would divide by zero.
    #[error(
        "{mode} run: singular input map at t = {t:.3} s: feature {feature} = {value:e} ({reason})"
    )]
    Singular {
        /// The mode that hit it.
        mode: String,
        /// Time of the sample.
        t: f64,
        /// The feature that left its bound.
        feature: &'static str,
        /// Its value.
        value: f64,
        /// The system's description of its singularity.
        reason: String,
    },
    /// A map of the flat system failed.
    #[error("{mode} run at t = {t:.3} s: {source}")]
    Flat {
        /// The mode.
        mode: String,
        /// Time of the sample.
        t: f64,
        /// What failed.
        source: FlatError,
    },
    /// Encoding, encryption, evaluation or decryption failed.
    #[error("{mode} run at t = {t:.3} s: {source}")]
    Domain {
        /// The mode.
        mode: String,
        /// Time of the sample.
        t: f64,
        /// What failed.
        source: DomainError,
    },
    /// The plant's ODE solver failed.
    #[error("{mode} run at t = {t:.3} s: plant integration: {source}")]
    Ode {
        /// The mode.
        mode: String,
        /// Time of the sample.
        t: f64,
        /// What failed.
        source: OdeError,
    },
    /// Gains or dimensions inconsistent.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// A flat-system error outside the loop (setup).
    #[error(transparent)]
    Setup(#[from] FlatError),
    /// Horizon and period must be positive and finite (the horizon may be
    /// `inf`: a run until stopped).
    #[error(
        "horizon ({horizon}) and period ({period}) must be positive and finite (or the horizon inf)"
    )]
    BadTiming {
        /// The horizon asked for, seconds.
        horizon: f64,
        /// The period asked for, seconds.
        period: f64,
    },
    /// A gain of the design is NaN or infinite.
    #[error("gain {value} is not finite")]
    NonFiniteGain {
        /// The offending entry.
        value: f64,
    },
    /// A packed layout needs chains of one order, as many chains and cloud
    /// outputs as it was made for.
    #[error(
        "layout {layout:?} does not fit chains of orders {orders:?} with {blocks} cloud \
         output(s) (packed layouts need chains of one order)"
    )]
    Packing {
        /// The layout.
        layout: crate::closed_loop::layout::Layout,
        /// Cloud outputs.
        blocks: usize,
        /// Chain orders.
        orders: Vec<usize>,
    },
    /// A domain whose values carry another number of lanes than the layout.
    #[error("layout {layout:?} carries {expected} lane(s) per value; the domain carries {got}")]
    Lanes {
        /// The plan's layout.
        layout: crate::closed_loop::layout::Layout,
        /// Its lanes per value.
        expected: usize,
        /// The domain's.
        got: usize,
    },
    /// Every robot of a fleet's set stopped (each one's reason is in the
    /// run's statistics, `RunStats::stopped`).
    #[error("{mode}: all {robots} robots of the set stopped")]
    FleetStopped {
        /// The run's mode.
        mode: String,
        /// Robots in the set.
        robots: usize,
    },
    /// A fleet needs chains of one order, to share lanes.
    #[error("a fleet needs chains of equal order to share lanes; the system's are {orders:?}")]
    FleetOrders {
        /// The system's chain orders.
        orders: Vec<usize>,
    },
    /// The plant program runs one set of ciphertexts (one session) so far.
    #[error(
        "a fleet of {robots} robots needs {sets} ciphertext sets; the plant program runs one set (one session) so far"
    )]
    FleetOverNetwork {
        /// Robots asked for.
        robots: usize,
        /// Sets they need.
        sets: usize,
    },
    /// A fleet of no robots.
    #[error("a fleet needs at least one robot")]
    NoRobots,
    /// A record selection naming a robot the fleet does not have.
    #[error("robot {robot} is not in the fleet of {robots} robot(s) (indices 0..{robots})")]
    NoSuchRobot {
        /// The index asked for.
        robot: usize,
        /// Robots of the fleet.
        robots: usize,
    },
    /// A sample of the cloud circuit is not linear in its inputs, so the
    /// regions layout cannot carry it as a matrix.
    #[error("the cloud sample is not linear in its inputs (output {output})")]
    NotLinear {
        /// The output (ẑ⁺'s values, then v) that is not.
        output: usize,
    },
    /// The regions layout's coefficients differ per lane; public gains are
    /// plain constants that multiply every lane alike.
    #[error("public (clear) gains cannot run the regions layout: use lanes or per-value packing")]
    ClearGainsInRegions,
    /// Clear gains multiply every lane alike, so packed chains must share them.
    #[error("clear gains with packed chains need the same gains on every chain")]
    UnevenClearGains,
    /// The system has no chains to pack.
    #[error("the system has no Brunovsky chains")]
    NoChains,
    /// The session with a remote cloud failed.
    #[error("{mode} run at t = {t:.3} s: {source}")]
    Session {
        /// The mode.
        mode: String,
        /// Time of the sample.
        t: f64,
        /// What failed.
        source: Box<super::session::SessionError>,
    },
    /// A public plan that does not match what the receiver computes.
    #[error("plan mismatch: {what}")]
    PlanMismatch {
        /// What differs.
        what: &'static str,
    },
    /// Recording.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Report computation.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// Figures.
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// An endless run (`horizon` = inf) asked for several modes, which run
    /// one after another.
    #[error("an endless run (horizon inf) runs one mode: choose --mode clear or --mode encrypted")]
    EndlessModes,
    /// Files.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        source: std::io::Error,
    },
    /// The CKKS parameters could not be built.
    #[error(transparent)]
    Params(#[from] crate::ckks::ParamsError),
    /// The noise model of the parameters could not be built.
    #[error(transparent)]
    NoiseModel(#[from] crate::scalar::NoiseModelError),
    /// Keys could not be generated.
    #[error("key generation: {0}")]
    Keys(DomainError),
    /// The certificate could not be computed.
    #[error("certificate: {0}")]
    Certificate(#[from] crate::control::certificate::CertError),
    /// A report or certificate could not be turned into JSON.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
}
