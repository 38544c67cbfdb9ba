//! Named parameter sets and the rule that turns a circuit depth into a
//! checked CKKS chain, gathered in one place (as Lattigo's presets are).

use super::error::ParamsError;
use super::params::{ModuliSpec, Params, ParamsLiteral, SecretDistribution};
use super::security::SecurityLevel;

/// Ring degrees [`Params::smallest_secure`] tries, smallest first.
pub const SECURE_LOG_N: std::ops::RangeInclusive<u32> = 12..=15;

impl ParamsLiteral {
    /// The chain for `depth` rescalings at scale 2^`log_scale`: a 60-bit base
    /// prime, one prime of `log_scale` bits per level (close to Δ, so
    /// rescaling keeps the scale near Δ), one 60-bit special prime, 128-bit
    /// security required.
    pub fn for_depth(log_n: u32, depth: usize, log_scale: u32) -> ParamsLiteral {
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
}

impl Params {
    /// The parameters of the paper: N = 2^14, q = 60, 40, 40 bits, one
    /// 60-bit special prime, Δ = 2^40, 128-bit secure (log2 QP ≈ 200 ≤ 438).
    pub fn paper() -> Params {
        Params::new(ParamsLiteral {
            log_n: 14,
            moduli: ModuliSpec::Bits(vec![60, 40, 40]),
            special: ModuliSpec::Bits(vec![60]),
            log_scale: 40,
            secret: SecretDistribution::UniformTernary,
            security: SecurityLevel::Bits128,
            dnum: None,
        })
        .expect("the paper preset is valid and secure") // checked by a unit test
    }

    /// INSECURE small parameters for fast tests: N = 2^11, q = 55, 40, 40, 40
    /// bits (depth 3), special 55 bits, Δ = 2^40. Never use for real data.
    pub fn insecure_test() -> Params {
        Params::new(ParamsLiteral {
            log_n: 11,
            moduli: ModuliSpec::Bits(vec![55, 40, 40, 40]),
            special: ModuliSpec::Bits(vec![55]),
            log_scale: 40,
            secret: SecretDistribution::UniformTernary,
            security: SecurityLevel::Insecure,
            dnum: None,
        })
        .expect("the insecure test preset is consistent") // checked by a unit test
    }

    /// The smallest ring in [`SECURE_LOG_N`] whose [`ParamsLiteral::for_depth`]
    /// chain is 128-bit secure; the largest ring's error when none is.
    pub fn smallest_secure(depth: usize, log_scale: u32) -> Result<Params, ParamsError> {
        let mut last = None;
        for log_n in SECURE_LOG_N {
            match Params::new(ParamsLiteral::for_depth(log_n, depth, log_scale)) {
                Ok(p) => return Ok(p),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or(ParamsError::EmptyModuli { what: "ring" }))
    }
}

/// log2 of the default scale Δ: the paper's 2^40.
pub const DEFAULT_LOG_SCALE: u32 = 40;
