//! How a loop's CKKS parameters are chosen once its depth is known.

use crate::ckks::{Params, ParamsError, ParamsLiteral};

/// The ring a plan asks for; the chain for the loop's depth comes from
/// [`ParamsLiteral::for_depth`] either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ParamsChoice {
    /// The paper's ring, N = 2^14.
    #[default]
    Seed,
    /// The smallest 128-bit-secure ring for the depth.
    Auto,
}

impl ParamsChoice {
    /// Checked parameters for a loop of `depth` levels per sample at scale
    /// 2^`log_scale`: the rescaling chain of [`ParamsLiteral::for_depth`],
    /// or, for a loop that never rescales (`rescales` false: every reply a
    /// pending product at the top level), the capacity chain of
    /// [`ParamsLiteral::for_pending`].
    pub fn params(
        self,
        depth: usize,
        log_scale: u32,
        rescales: bool,
    ) -> Result<Params, ParamsError> {
        let literal = |log_n| {
            if rescales {
                ParamsLiteral::for_depth(log_n, depth, log_scale)
            } else {
                ParamsLiteral::for_pending(log_n, depth, log_scale)
            }
        };
        match self {
            ParamsChoice::Seed => Params::new(literal(14)),
            ParamsChoice::Auto => Params::smallest_secure_of(literal),
        }
    }
}
