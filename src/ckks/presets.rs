//! Named parameter sets and the rule that turns a circuit depth into a
//! checked CKKS chain, gathered in one place (as Lattigo's presets are).

use super::error::ParamsError;
use super::params::{ModuliSpec, Params, ParamsLiteral, SecretDistribution};
use super::security::SecurityLevel;

/// Ring degrees [`Params::smallest_secure`] tries, smallest first.
pub const SECURE_LOG_N: std::ops::RangeInclusive<u32> = 12..=15;

/// log₂ of the scale Δ the planner and `flatcrypt simulate` use by default:
/// the smallest that keeps flooded decryptions (30 statistical bits, 2^14
/// decryptions per key) of the unicycle loop within 1e-4 of the clear run
/// over the paper's 15 s (docs/security.md, "Flooding in the loop").
pub const DEFAULT_LOG_SCALE: u32 = 56;

/// log₂ of the |value| a one-prime base must hold at scale Δ: above
/// Δ = 2^51 a 60-bit prime no longer leaves this much and the base takes a
/// second prime.
pub const BASE_MAGNITUDE_BITS: u32 = 4;

/// The largest prime [`ParamsLiteral::for_depth`] puts in a chain, bits.
const PRIME_BITS: u32 = 60;

/// The smallest second base prime, bits (an NTT-friendly prime ≡ 1 mod 2N
/// exists below 2^20 for every N ≤ 2^15).
const MIN_PRIME_BITS: u32 = 20;

impl ParamsLiteral {
    /// The chain for `depth` rescalings at scale 2^`log_scale`: a base, one
    /// prime of `log_scale` bits per level (close to Δ, so rescaling keeps
    /// the scale near Δ), one 60-bit special prime, 128-bit security
    /// required. The base is what the lowest level holds: a value there
    /// carries Δ·|x| below Q_base / 2^(1 + HEADROOM_BITS), so the base has
    /// at least log_scale + BASE_MAGNITUDE_BITS + HEADROOM_BITS + 1 bits:
    /// one 60-bit prime up to Δ = 2^51 (the paper's chain), above it a
    /// 60-bit prime and a second of at least 20 bits (a lone 60-bit base is
    /// what capped Δ near 2^54). The second prime's slack matters: a base
    /// of exactly that size ([45, 20] at Δ = 2^56) leaves the estimate ẑ,
    /// a product at Δ², no level to drop to and costs 0.4 MB more downlink
    /// per unicycle sample than [60, 20].
    pub fn for_depth(log_n: u32, depth: usize, log_scale: u32) -> ParamsLiteral {
        let base = log_scale + BASE_MAGNITUDE_BITS + super::HEADROOM_BITS + 1;
        let mut moduli = vec![PRIME_BITS];
        if base > PRIME_BITS {
            moduli.push((base - PRIME_BITS).max(MIN_PRIME_BITS));
        }
        moduli.extend(std::iter::repeat_n(log_scale, depth));
        ParamsLiteral {
            log_n,
            moduli: ModuliSpec::Bits(moduli),
            special: ModuliSpec::Bits(vec![PRIME_BITS]),
            log_scale,
            secret: SecretDistribution::UniformTernary,
            security: SecurityLevel::Bits128,
            dnum: None,
        }
    }
}

impl ParamsLiteral {
    /// The chain for a circuit that never rescales and leaves its products
    /// pending at the top level, `depth` multiplications deep (scale
    /// Δ^(depth+1)), holding values below 2^`value_bits` (margin included):
    /// no prime has to match Δ, so the chain is only the capacity such a
    /// product needs — ⌈(depth + 1)·log_scale + value_bits + 1⌉ bits — in
    /// 60-bit primes and a remainder (at least 20 bits), the smallest first
    /// and a 60-bit prime on top (the engine wants the top prime above Δ).
    /// For the regions layout at Δ = 2^56 and the generic
    /// [`BASE_MAGNITUDE_BITS`] + [`HEADROOM_BITS`](super::HEADROOM_BITS)
    /// that is [20, 41, 60], 121 bits, where [`ParamsLiteral::for_depth`]'s
    /// rescaling chain takes [60, 20, 56], 136; a planner whose dry run
    /// bounds the values asks for less and may get [60, 60], one limb fewer
    /// in every transform and product.
    pub fn for_pending(log_n: u32, depth: usize, log_scale: u32, value_bits: f64) -> ParamsLiteral {
        let capacity = ((depth as u32 + 1) as f64 * log_scale as f64 + value_bits.max(0.0) + 1.0)
            .ceil() as u32;
        let mut rest = capacity.saturating_sub(PRIME_BITS);
        let mut moduli = Vec::new();
        while rest > PRIME_BITS {
            moduli.push(PRIME_BITS);
            rest -= PRIME_BITS;
        }
        if rest > 0 {
            if rest < MIN_PRIME_BITS {
                // Too small for a prime of its own: split the last 60 bits
                // and the remainder into two primes of at least 20 bits.
                let last = moduli.pop().unwrap_or(0);
                let total = last + rest;
                moduli.push(MIN_PRIME_BITS.max(total.saturating_sub(MIN_PRIME_BITS)));
                moduli.push(MIN_PRIME_BITS);
            } else {
                moduli.push(rest);
            }
        }
        moduli.sort_unstable();
        moduli.push(PRIME_BITS);
        ParamsLiteral {
            moduli: ModuliSpec::Bits(moduli),
            ..ParamsLiteral::for_depth(log_n, depth, log_scale)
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
        Params::smallest_secure_of(|log_n| ParamsLiteral::for_depth(log_n, depth, log_scale))
    }

    /// The smallest ring of [`SECURE_LOG_N`] whose chain `literal(log_n)`
    /// is 128-bit secure (and otherwise valid).
    pub fn smallest_secure_of(
        literal: impl Fn(u32) -> ParamsLiteral,
    ) -> Result<Params, ParamsError> {
        let mut last = None;
        for log_n in SECURE_LOG_N {
            match Params::new(literal(log_n)) {
                Ok(p) => return Ok(p),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or(ParamsError::EmptyModuli { what: "ring" }))
    }
}
