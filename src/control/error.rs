//! Why a control design or a cloud step was refused.

/// Everything that can go wrong in `control`: bad designs are caught at
/// design time, bad shapes (e.g. from a peer) at the step boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A Brunovsky form needs at least one chain.
    #[error("a Brunovsky form needs at least one chain of integrators")]
    NoChains,
    /// A chain of order 0 has no state.
    #[error("chain {chain} has order 0; every chain needs order >= 1")]
    ZeroOrder {
        /// Index of the offending chain.
        chain: usize,
    },
    /// A pole list of the wrong length for the system it is placed on.
    #[error("expected {expected} poles, got {got}")]
    PoleCount {
        /// Poles needed (the chain order or the state dimension).
        expected: usize,
        /// Poles given.
        got: usize,
    },
    /// A NaN or infinite pole.
    #[error("pole {index} is not finite")]
    NonFinitePole {
        /// Position in the list.
        index: usize,
    },
    /// A complex pole without its conjugate: no real gain can place it.
    #[error("pole {index} = {re} + {im}i has no complex-conjugate partner")]
    UnpairedPole {
        /// Position in the list.
        index: usize,
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// A vector or matrix of the wrong size.
    #[error("{what}: expected size {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Size needed.
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// A matrix argument that is not finite.
    #[error("{what} contains NaN or infinity")]
    NonFinite {
        /// Which argument.
        what: &'static str,
    },
    /// `place`/`acker` on a multi-input system.
    #[error("place/acker handle a single input; B has {columns} columns (use lqr)")]
    MultiInput {
        /// Columns of B.
        columns: usize,
    },
    /// The controllability matrix is (numerically) singular.
    #[error("(A, B) is not controllable (controllability matrix is singular)")]
    Uncontrollable,
    /// A weight that must be positive definite is not.
    #[error("{what} is not symmetric positive definite")]
    NotPositiveDefinite {
        /// Which weight.
        what: &'static str,
    },
    /// The Riccati solver did not produce a checked stabilizing solution.
    #[error("Riccati equation: {reason}")]
    Riccati {
        /// What failed (no convergence, residual, not stabilizing).
        reason: String,
    },
    /// A sample period that is not a positive finite number.
    #[error("sample period must be positive and finite, got {step}")]
    BadStep {
        /// The period given.
        step: f64,
    },
}
