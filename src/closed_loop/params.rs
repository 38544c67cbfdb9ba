//! Choosing CKKS parameters for a loop from the depth `Bound` reports.

use crate::ckks::{
    ModuliSpec, Params, ParamsError, ParamsLiteral, SecretDistribution, SecurityLevel,
};

/// How `simulate` picks the CKKS parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamsChoice {
    /// The paper's ring, N = 2^14, Δ = 2^40, with as many 40-bit primes as
    /// the loop's depth needs.
    Seed,
    /// The smallest 128-bit-secure ring for the depth.
    Auto,
}

/// The chain for `depth` rescalings per sample: a 60-bit base prime, one
/// prime of `log_scale` bits per level (close to Δ = 2^log_scale, so
/// rescaling keeps the scale near Δ), one 60-bit special prime.
pub fn literal(log_n: u32, depth: usize, log_scale: u32) -> ParamsLiteral {
    let mut moduli = vec![60];
    moduli.extend(std::iter::repeat_n(log_scale, depth));
    ParamsLiteral {
        log_n,
        moduli: ModuliSpec::Bits(moduli),
        special: ModuliSpec::Bits(vec![60]),
        log_scale,
        secret: SecretDistribution::UniformTernary,
        security: SecurityLevel::Bits128,
        dnum: None,
    }
}

/// Parameters for a loop of `depth` levels per sample at scale 2^log_scale.
pub fn choose(choice: ParamsChoice, depth: usize, log_scale: u32) -> Result<Params, ParamsError> {
    match choice {
        ParamsChoice::Seed => Params::new(literal(14, depth, log_scale)),
        ParamsChoice::Auto => {
            let mut last = None;
            for log_n in 12..=15 {
                match Params::new(literal(log_n, depth, log_scale)) {
                    Ok(p) => return Ok(p),
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap_or(ParamsError::EmptyModuli { what: "ring" }))
        }
    }
}
