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
    /// An option out of range.
    #[error("invalid option: {0}")]
    Option(String),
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
    /// Keys or noise model could not be built.
    #[error("{0}")]
    Crypto(String),
}
