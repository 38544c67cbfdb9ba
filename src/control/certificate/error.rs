//! Why a certificate could not be issued: one structured error type for
//! every stage (inputs, Lyapunov solves, series summation).

use crate::control::lyapunov::LyapError;

/// Why a certificate could not be issued.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertError {
    /// No chain was given.
    #[error("no chains given")]
    NoChains,
    /// A chain of order zero has no state.
    #[error("chain {chain} has order 0")]
    ZeroOrder { chain: usize },
    /// The number of gain vectors differs from the number of chains.
    #[error("{which}: {got} gain vectors for {expected} chains")]
    GainCount {
        which: &'static str,
        expected: usize,
        got: usize,
    },
    /// A gain vector's length differs from its chain's order.
    #[error("{which} of chain {chain}: length {got}, order {expected}")]
    GainLength {
        chain: usize,
        which: &'static str,
        expected: usize,
        got: usize,
    },
    /// An input matrix or gain contains NaN or ∞.
    #[error("{what} has a non-finite entry")]
    NonFinite { what: &'static str },
    /// The error system is larger than the Lyapunov solver accepts.
    #[error("error system has {error_dim} states, maximum {max}")]
    TooLarge { error_dim: usize, max: usize },
    /// A scalar parameter is out of its range.
    #[error("invalid {what}: {value}")]
    InvalidParameter { what: &'static str, value: f64 },
    /// A given matrix has the wrong shape.
    #[error("{what} is {rows}×{cols}, expected {expected_rows}×{expected_cols}")]
    Shape {
        what: &'static str,
        rows: usize,
        cols: usize,
        expected_rows: usize,
        expected_cols: usize,
    },
    /// The Runge–Kutta tableau is not explicit or not finite.
    #[error("tableau must be explicit (strictly lower-triangular a, finite a and b)")]
    InvalidTableau,
    /// The Lyapunov matrix is not positive definite (it should be, for a stable matrix).
    #[error("Lyapunov matrix not positive definite: λ_min = {lambda_min}")]
    NotPositiveDefinite { lambda_min: f64 },
    /// Matrix powers decay too slowly to sum the series.
    #[error("powers did not decay below the tail target within {terms} terms")]
    SlowDecay { terms: usize },
    /// The estimate-dependent input map feeds back too strongly for the
    /// small-gain bound of the loop that runs.
    #[error(
        "loop gain of the input-map mismatch is {gain} (must be < 1): the loop that runs is not certified"
    )]
    LoopGain { gain: f64 },
    /// A mismatch of the loop that runs needs the per-channel noise bounds.
    #[error("a loop mismatch needs `noise` given as channels (v, z, y)")]
    MismatchNeedsChannels,
    /// A Lyapunov/stability step failed; `stage` names which matrix.
    #[error("{stage}: {source}")]
    Lyapunov {
        stage: &'static str,
        source: LyapError,
    },
}

impl From<LyapError> for CertError {
    fn from(source: LyapError) -> Self {
        CertError::Lyapunov {
            stage: "linear algebra",
            source,
        }
    }
}

pub(super) fn at(stage: &'static str) -> impl Fn(LyapError) -> CertError {
    move |source| CertError::Lyapunov { stage, source }
}
