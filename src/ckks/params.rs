//! CKKS parameters: a plain [`ParamsLiteral`] checked once into immutable,
//! cheaply cloned [`Params`] holding every precomputed constant (NTT plans,
//! per-level basis converters, rescaling and key-switching constants, the
//! encoder's FFT tables).

use super::error::ParamsError;
use super::fft::SpecialFft;
use super::levels::{LevelCtx, Partition, level_ctx, relin_digits};
use super::security::{self, SecurityLevel};
use crate::math::modular::Modulus;
use crate::math::ntt::NttPlan;
use crate::math::primes::{is_ntt_friendly, ntt_primes};
use crate::math::rns::{MAX_LIMBS, RnsBasis};
use std::ops::Range;
use std::sync::Arc;

/// How a list of primes is given: bit sizes (primes near 2^bits are
/// generated) or explicit primes (checked).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ModuliSpec {
    /// Bit sizes; primes are chosen ≡ 1 mod 2N, as close to 2^bits as possible.
    Bits(Vec<u32>),
    /// Explicit NTT-friendly primes.
    Primes(Vec<u64>),
}

/// Distribution of the secret key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SecretDistribution {
    /// Coefficients uniform in {−1, 0, 1} (what the security table assumes).
    UniformTernary,
}

/// Unchecked parameters, as a user writes them.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ParamsLiteral {
    /// log2 of the ring degree N (N/2 slots).
    pub log_n: u32,
    /// Ciphertext moduli q_0 (first, largest headroom), q_1, …, q_L.
    pub moduli: ModuliSpec,
    /// Special primes P for hybrid key switching.
    pub special: ModuliSpec,
    /// log2 of the default encoding scale Δ.
    pub log_scale: u32,
    /// Secret-key distribution.
    pub secret: SecretDistribution,
    /// Required security level (checked against the standard's table).
    pub security: SecurityLevel,
    /// Key-switching digits; `None` = ⌈(L+1)/K⌉ (digits of K limbs, K special primes).
    pub dnum: Option<usize>,
}

pub(crate) struct ParamsInner {
    pub literal: ParamsLiteral,
    pub n: usize,
    pub q: Vec<u64>,
    pub p: Vec<u64>,
    /// q then p, as moduli and plans (the "full chain" limb order of keys).
    pub moduli: Vec<Modulus>,
    pub plans: Vec<NttPlan>,
    pub q_basis: RnsBasis,
    pub levels: Vec<LevelCtx>,
    pub fft: SpecialFft,
    pub fingerprint: u64,
    pub log_qp: f64,
}

/// Checked, immutable CKKS parameters; clones share one allocation.
#[derive(Clone)]
pub struct Params(pub(crate) Arc<ParamsInner>);

impl std::fmt::Debug for Params {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Params(N=2^{}, q={:?}, p={:?}, log_scale={}, fingerprint={:016x})",
            self.0.literal.log_n, self.0.q, self.0.p, self.0.literal.log_scale, self.0.fingerprint
        )
    }
}

impl PartialEq for Params {
    fn eq(&self, other: &Self) -> bool {
        self.0.fingerprint == other.0.fingerprint
    }
}

fn resolve(spec: &ModuliSpec, n: usize, taken: &mut Vec<u64>) -> Result<Vec<u64>, ParamsError> {
    let mut out = Vec::new();
    match spec {
        ModuliSpec::Bits(bits) => {
            for &b in bits {
                let min = (2 * n as u64 * 4).ilog2() + 1;
                if !(min..=61).contains(&b) {
                    return Err(ParamsError::BitSizeOutOfRange {
                        bits: b,
                        min,
                        max: 61,
                        n,
                    });
                }
                let p = ntt_primes(b, n, 1, taken).ok_or(ParamsError::NoPrimes { bits: b, n })?[0];
                taken.push(p);
                out.push(p);
            }
        }
        ModuliSpec::Primes(ps) => {
            for &p in ps {
                if p >= 1 << 62 || !is_ntt_friendly(p, n) {
                    return Err(ParamsError::NotNttFriendly { prime: p, n });
                }
                if taken.contains(&p) {
                    return Err(ParamsError::DuplicatePrime { prime: p });
                }
                taken.push(p);
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// FNV-1a over the resolved parameters: equal fingerprints ⇔ same ring,
/// moduli, scale and key-switching layout (both partitions: a key built by
/// a build with other relinearization digits is refused by fingerprint).
fn fingerprint(
    lit: &ParamsLiteral,
    q: &[u64],
    p: &[u64],
    dnum: usize,
    relin: &[Range<usize>],
) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    eat(lit.log_n as u64);
    eat(lit.log_scale as u64);
    eat(dnum as u64);
    eat(q.len() as u64);
    q.iter().chain(p).for_each(|&x| eat(x));
    relin.iter().for_each(|d| eat(d.end as u64));
    h
}

pub(crate) fn log2_prod(ps: &[u64]) -> f64 {
    ps.iter().map(|&p| (p as f64).log2()).sum()
}

impl Params {
    /// Checks `lit` and precomputes everything; refuses insecure (unless
    /// `SecurityLevel::Insecure`) and inconsistent sets with a structured error.
    pub fn new(lit: ParamsLiteral) -> Result<Params, ParamsError> {
        let (min_log_n, max_log_n) = match lit.security {
            SecurityLevel::Insecure => (4, 16),
            _ => (10, 15),
        };
        if !(min_log_n..=max_log_n).contains(&lit.log_n) {
            return Err(ParamsError::LogNOutOfRange {
                log_n: lit.log_n,
                min: min_log_n,
                max: max_log_n,
            });
        }
        let n = 1usize << lit.log_n;
        let mut taken = Vec::new();
        let q = resolve(&lit.moduli, n, &mut taken)?;
        let p = resolve(&lit.special, n, &mut taken)?;
        if q.is_empty() {
            return Err(ParamsError::EmptyModuli {
                what: "ciphertext moduli",
            });
        }
        if p.is_empty() {
            return Err(ParamsError::EmptyModuli {
                what: "special primes",
            });
        }
        if q.len() + p.len() > MAX_LIMBS {
            return Err(ParamsError::TooManyLimbs {
                limbs: q.len() + p.len(),
                max: MAX_LIMBS,
            });
        }
        let log_qp = log2_prod(&q) + log2_prod(&p);
        if let Some(limit) = security::max_log_qp(lit.log_n, lit.security)
            && log_qp > limit as f64
        {
            return Err(ParamsError::Insecure {
                log_qp,
                limit,
                n,
                level: lit.security.bits(),
            });
        }
        // The first rescale divides by the top prime q_L: a scale above it
        // would grow instead of staying near Δ. The primes below may be
        // smaller (a base of several primes holds magnitude × scale, see
        // `ParamsLiteral::for_depth`); a lone prime must exceed the scale.
        let top_bits = (q[q.len() - 1] as f64).log2();
        let max_scale = (top_bits.round() as u32).min(log2_prod(&q).ceil() as u32 - 1);
        if lit.log_scale == 0 || lit.log_scale > max_scale {
            return Err(ParamsError::ScaleTooLarge {
                log_scale: lit.log_scale,
                max: max_scale,
            });
        }
        let limbs = q.len();
        let dnum = lit.dnum.unwrap_or(limbs.div_ceil(p.len()));
        if !(1..=limbs).contains(&dnum) {
            return Err(ParamsError::InvalidDnum { dnum, limbs });
        }
        let alpha = limbs.div_ceil(dnum);
        if alpha > 15 {
            return Err(ParamsError::InvalidDnum { dnum, limbs });
        }
        let digits: Vec<Range<usize>> = (0..limbs)
            .step_by(alpha)
            .map(|s| s..(s + alpha).min(limbs))
            .collect();
        let digit_bits = digits
            .iter()
            .map(|d| log2_prod(&q[d.clone()]))
            .fold(0.0, f64::max);
        let p_bits = log2_prod(&p);
        if p_bits < digit_bits - 1.0 {
            return Err(ParamsError::SpecialTooSmall { p_bits, digit_bits });
        }
        let relin_digits = relin_digits(&q, p_bits, lit.log_scale, digit_bits);
        let all: Vec<u64> = q.iter().chain(&p).copied().collect();
        // Every prime was checked NTT-friendly and < 2^62 above, so both constructors succeed.
        let moduli: Vec<Modulus> = all
            .iter()
            .map(|&x| Modulus::new(x).expect("checked < 2^62"))
            .collect();
        let plans: Vec<NttPlan> = all
            .iter()
            .map(|&x| NttPlan::new(n, x).expect("checked NTT-friendly"))
            .collect();
        let q_basis = RnsBasis::new(&q).ok_or(ParamsError::DuplicatePrime { prime: q[0] })?;
        let levels = (0..limbs)
            .map(|l| level_ctx(l, &moduli, &plans, limbs, [&digits, &relin_digits]))
            .collect::<Option<Vec<_>>>()
            .ok_or(ParamsError::DuplicatePrime { prime: q[0] })?;
        let fingerprint = fingerprint(&lit, &q, &p, dnum, &relin_digits);
        Ok(Params(Arc::new(ParamsInner {
            fft: SpecialFft::new(n),
            literal: lit,
            n,
            q,
            p,
            moduli,
            plans,
            q_basis,
            levels,
            fingerprint,
            log_qp,
        })))
    }

    /// Ring degree N.
    pub fn n(&self) -> usize {
        self.0.n
    }
    /// Number of slots N/2.
    pub fn slots(&self) -> usize {
        self.0.n / 2
    }
    /// Highest level L (a fresh ciphertext has L + 1 limbs).
    pub fn max_level(&self) -> usize {
        self.0.q.len() - 1
    }
    /// The default scale Δ = 2^log_scale.
    pub fn default_scale(&self) -> f64 {
        2f64.powi(self.0.literal.log_scale as i32)
    }
    /// Ciphertext primes q_0..q_L.
    pub fn q(&self) -> &[u64] {
        &self.0.q
    }
    /// Special primes.
    pub fn special_primes(&self) -> &[u64] {
        &self.0.p
    }
    /// log2(Q·P), the quantity the security table bounds.
    pub fn log_qp(&self) -> f64 {
        self.0.log_qp
    }
    /// log2(Q_ℓ) at a level (0 for a level that does not exist).
    pub fn log_q_at(&self, level: usize) -> f64 {
        self.0.levels.get(level).map_or(0.0, |l| l.log_q)
    }
    /// Number of key-switching digits of the Galois (rotation and
    /// conjugation) keys.
    pub fn dnum(&self) -> usize {
        self.digit_count(Partition::Fine)
    }
    /// Number of digits of the relinearization key: the coarsest digits of
    /// modulus ≤ P·Δ·2^-10 (never more than [`Params::dnum`]).
    pub fn relin_dnum(&self) -> usize {
        self.digit_count(Partition::Relin)
    }
    /// Primes per relinearization digit, from q_0 up (for noise models).
    pub fn relin_digit_primes(&self) -> Vec<usize> {
        self.top_digits(Partition::Relin)
            .iter()
            .map(|d| d.len())
            .collect()
    }
    /// The top-level digits of `partition`.
    pub(crate) fn top_digits(&self, partition: Partition) -> &[std::ops::Range<usize>] {
        self.0
            .levels
            .last()
            .map_or(&[], |l| &l.digits(partition).ranges[..])
    }
    /// Whether some relinearization digit exceeds P (by more than the one
    /// bit the fine digits may): such a key only relinearizes tensors at a
    /// product's scale, where its key-switch error is negligible.
    pub fn relin_digits_exceed_special(&self) -> bool {
        let log_p: f64 = self.0.p.iter().map(|&p| (p as f64).log2()).sum();
        self.top_digits(Partition::Relin).iter().any(|d| {
            self.0.q[d.clone()]
                .iter()
                .map(|&q| (q as f64).log2())
                .sum::<f64>()
                > log_p + 1.0
        })
    }
    /// Number of top-level digits of `partition` (a key's digit count).
    pub(crate) fn digit_count(&self, partition: Partition) -> usize {
        self.top_digits(partition).len()
    }
    /// The literal these parameters were built from.
    pub fn literal(&self) -> &ParamsLiteral {
        &self.0.literal
    }
    /// 64-bit fingerprint identifying these parameters (carried by every
    /// ciphertext and key to detect mixing).
    pub fn fingerprint(&self) -> u64 {
        self.0.fingerprint
    }
    /// The highest standard security level met (128/192/256), or 0.
    pub fn security_bits(&self) -> u32 {
        security::achieved(self.0.literal.log_n, self.0.log_qp).map_or(0, |l| l.bits())
    }

    pub(crate) fn level(&self, l: usize) -> &LevelCtx {
        &self.0.levels[l]
    }
    /// Moduli q_0..=q_ℓ.
    pub(crate) fn q_moduli(&self, l: usize) -> &[Modulus] {
        &self.0.moduli[..=l]
    }
    /// NTT plans of q_0..=q_ℓ.
    pub(crate) fn q_plans(&self, l: usize) -> &[NttPlan] {
        &self.0.plans[..=l]
    }
    /// Index in the full chain (q then p) of limb k of a QP_ℓ polynomial.
    pub(crate) fn qp_global(&self, l: usize, k: usize) -> usize {
        if k <= l {
            k
        } else {
            self.0.q.len() + (k - l - 1)
        }
    }
}
