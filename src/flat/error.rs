//! Why a flatness map could not be evaluated.

use super::check::Equation;

/// Errors of flat systems: singular points (named), wrong shapes, unknown names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlatError {
    /// The flatness maps are singular here (e.g. the unicycle at v = 0).
    #[error("{system}: singular point: {reason}")]
    Singular {
        /// System name.
        system: &'static str,
        /// Which singularity, in words (from the system's `singular` guard).
        reason: &'static str,
    },
    /// A slice of the wrong length.
    #[error("{system}: {what} has length {got}, expected {expected}")]
    Dimension {
        /// System name.
        system: &'static str,
        /// Which argument.
        what: &'static str,
        /// Length needed.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// No built-in system of that name.
    #[error("unknown system {name:?}; known: {known}")]
    UnknownSystem {
        /// The name asked for.
        name: String,
        /// The names there are, comma separated.
        known: String,
    },
    /// A reference trajectory that cannot be evaluated.
    #[error("reference: {reason}")]
    BadReference {
        /// What is wrong.
        reason: String,
    },
    /// A cloud output is not affine in the flat inputs, so the chains
    /// cannot share ciphertexts (the plant could not finish the sums).
    #[error(
        "cloud output {output} is not affine in the flat inputs: chains cannot be packed into slots"
    )]
    NotAffine {
        /// Index of the cloud output.
        output: usize,
    },
    /// The flatness self-check found an equation that Φ and Ψ do not satisfy.
    #[error(
        "{system}: flatness self-check failed: {equation} is off by {residual:.3e} (tolerance {tolerance:.0e}) at z = {at:?}"
    )]
    SelfCheckFailed {
        /// System name.
        system: &'static str,
        /// The equation with the largest residual (row and name).
        equation: Equation,
        /// Its residual, relative to 1 + magnitude.
        residual: f64,
        /// The residual allowed.
        tolerance: f64,
        /// The Brunovsky state z where it was largest.
        at: Vec<f64>,
    },
    /// A plant-side feature amplifies an error in the estimate without bound
    /// (atan2(0, 0), a division by a state that is 0) or beyond the limit.
    #[error(
        "{system}: feature `{feature}` is ill-conditioned at the estimate through state `{state}` (gain {gain:.3e}{}): list `{state}` under `extension` so the plant uses its own value (docs/flat-systems.md, \"Extension states\"), or start the observer elsewhere",
        estimate.as_ref().map(|e| format!(" along {e}")).unwrap_or_else(|| ", not finite".into())
    )]
    IllConditioned {
        /// System name.
        system: &'static str,
        /// The ill-conditioned feature, as the system names it.
        feature: &'static str,
        /// The state of x̂ = Φ(ẑ) it goes wrong through.
        state: &'static str,
        /// The estimate component the gain is taken along (`None`: the
        /// feature itself is not finite).
        estimate: Option<String>,
        /// |∂feature/∂estimate| (∞ when not finite).
        gain: f64,
    },
    /// The self-check could not find enough non-singular sample points.
    #[error("{system}: self-check found only {found} of {wanted} non-singular points")]
    TooSingular {
        /// System name.
        system: &'static str,
        /// Points found.
        found: usize,
        /// Points wanted.
        wanted: usize,
    },
}

/// Length check used by generated code: `Err(Dimension)` unless `got == expected`.
pub fn check_len(
    system: &'static str,
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), FlatError> {
    if got == expected {
        Ok(())
    } else {
        Err(FlatError::Dimension {
            system,
            what,
            expected,
            got,
        })
    }
}
