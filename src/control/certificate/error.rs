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
    ZeroOrder {
        /// Index of the chain.
        chain: usize,
    },
    /// The number of gain vectors differs from the number of chains.
    #[error("{which}: {got} gain vectors for {expected} chains")]
    GainCount {
        /// Feedback or observer gains.
        which: &'static str,
        /// Number of chains.
        expected: usize,
        /// Number of gain vectors given.
        got: usize,
    },
    /// A gain vector's length differs from its chain's order.
    #[error("{which} of chain {chain}: length {got}, order {expected}")]
    GainLength {
        /// Index of the chain.
        chain: usize,
        /// Feedback or observer gain.
        which: &'static str,
        /// The chain's order.
        expected: usize,
        /// The vector's length.
        got: usize,
    },
    /// An input matrix or gain contains NaN or ∞.
    #[error("{what} has a non-finite entry")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The error system is larger than the Lyapunov solver accepts.
    #[error("error system has {error_dim} states, maximum {max}")]
    TooLarge {
        /// Size of the error state, 2Σγᵢ.
        error_dim: usize,
        /// The solver's limit.
        max: usize,
    },
    /// A scalar parameter is out of its range.
    #[error("invalid {what}: {value}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A given matrix has the wrong shape.
    #[error("{what} is {rows}×{cols}, expected {expected_rows}×{expected_cols}")]
    Shape {
        /// Which matrix.
        what: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given (of the first row).
        cols: usize,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
    },
    /// The Runge–Kutta tableau is not explicit or not finite.
    #[error("tableau must be explicit (strictly lower-triangular a, finite a and b)")]
    InvalidTableau,
    /// The Lyapunov matrix is not positive definite (it should be, for a stable matrix).
    #[error("Lyapunov matrix not positive definite: λ_min = {lambda_min}")]
    NotPositiveDefinite {
        /// Its smallest eigenvalue.
        lambda_min: f64,
    },
    /// Matrix powers decay too slowly to sum the series.
    #[error("powers did not decay below the tail target within {terms} terms")]
    SlowDecay {
        /// Terms summed before giving up.
        terms: usize,
    },
    /// The estimate-dependent input map feeds back too strongly for the
    /// small-gain bound of the loop that runs.
    #[error(
        "loop gain of the input-map mismatch is {gain} (must be < 1): the loop that runs is not certified"
    )]
    LoopGain {
        /// The loop gain γ reached.
        gain: f64,
    },
    /// A mismatch of the loop that runs needs the per-channel noise bounds.
    #[error("a loop mismatch needs `noise` given as channels (v, z, y)")]
    MismatchNeedsChannels,
    /// A Lyapunov/stability step failed; `stage` names which matrix.
    #[error("{stage}: {source}")]
    Lyapunov {
        /// Which matrix (A_e, A_d, P, …).
        stage: &'static str,
        /// What the solver said.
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
