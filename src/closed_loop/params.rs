//! How a loop's CKKS parameters are chosen once its depth is known.

use crate::ckks::{Params, ParamsError, ParamsLiteral};

/// The ring a plan asks for; the chain for the loop's depth is the
/// [`Chain`] its circuit needs either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ParamsChoice {
    /// The paper's ring, N = 2^14.
    #[default]
    Seed,
    /// The smallest 128-bit-secure ring for the depth.
    Auto,
}

/// Which chain a loop's circuit needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Chain {
    /// A rescaling chain ([`ParamsLiteral::for_depth`]): some value the
    /// cloud returns is rescaled.
    Rescaling,
    /// A capacity chain ([`ParamsLiteral::for_pending`]) for a circuit that
    /// never rescales, holding values below 2^`value_bits`.
    Pending {
        /// log₂ of the |value| the chain must hold, its margin included.
        value_bits: f64,
    },
}

impl ParamsChoice {
    /// Checked parameters for a loop of `depth` levels per sample at scale
    /// 2^`log_scale` on the `chain` its circuit needs.
    pub fn params(self, depth: usize, log_scale: u32, chain: Chain) -> Result<Params, ParamsError> {
        let literal = |log_n| match chain {
            Chain::Rescaling => ParamsLiteral::for_depth(log_n, depth, log_scale),
            Chain::Pending { value_bits } => {
                ParamsLiteral::for_pending(log_n, depth, log_scale, value_bits)
            }
        };
        match self {
            ParamsChoice::Seed => Params::new(literal(14)),
            ParamsChoice::Auto => Params::smallest_secure_of(literal),
        }
    }
}
