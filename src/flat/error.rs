//! Why a flatness map could not be evaluated.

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
