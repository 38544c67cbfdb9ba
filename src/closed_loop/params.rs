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
    /// 2^`log_scale`.
    pub fn params(self, depth: usize, log_scale: u32) -> Result<Params, ParamsError> {
        match self {
            ParamsChoice::Seed => Params::new(ParamsLiteral::for_depth(14, depth, log_scale)),
            ParamsChoice::Auto => Params::smallest_secure(depth, log_scale),
        }
    }
}
