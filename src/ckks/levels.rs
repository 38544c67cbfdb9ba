//! Per-level constants of a parameter set: the limbs and NTT plans of
//! Q_ℓ ∪ P, the key-switching digits of both partitions and their basis
//! converters, and the rescaling and ModDown constants.

use super::evaluator::SCALE_TOLERANCE;
use super::params::log2_prod;
use crate::math::modular::{Modulus, ShoupConst};
use crate::math::ntt::NttPlan;
use crate::math::rns::BasisConverter;
use crate::math::simd::MAX_DOT_TERMS;
use std::ops::Range;

/// Which digit partition a key-switching key is built over. The key-switch
/// error grows with the digit moduli Q_j (≈ Q_j/P·N·σ), so the partition
/// follows the scale of what is switched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Partition {
    /// dnum digits of ⌈(L+1)/dnum⌉ limbs, each ≲ P: the error stays below
    /// one unit, as rotations and conjugation of values at scale Δ need.
    Fine = 0,
    /// The coarsest digits within the relinearization budget
    /// ([`relin_digits`]): relinearization only switches tensors at scale
    /// ≥ Δ², where an error ≲ Δ·2^-10 units is below the rescale's rounding.
    Relin = 1,
}

/// How far below P·Δ a relinearization digit's modulus stays, in bits. The
/// worst-case key-switch error of a tensor at scale Δ² is Σ_j
/// 16σN·α_j·Q_j/(P·Δ²) (docs/noise.md); the rescale that follows rounds by
/// B_scale ≈ 4.6N at scale ≈ Δ: with Q_j ≤ P·Δ·2^-10 the switch adds at
/// most ≈ 11·α_j·2^-10 of that rounding (2 % for two-prime digits).
const RELIN_MARGIN_BITS: f64 = 10.0;

/// The top-level relinearization digits for primes `q`, log2 P = `p_bits`,
/// Δ = 2^`log_scale`, fine digits of at most `fine_bits`. Products are
/// relinearized at their scale Δ², so the budget has Δ of headroom over P —
/// unless Δ is too small to lift a value to a product's scale exactly
/// (K = Δ must reach 1/(2·SCALE_TOLERANCE) = 2^31, see `Evaluator::align`),
/// where additions rescale pending products to ≈ Δ first. Never finer than
/// the fine digits (each fits the budget), so never more digits.
pub(crate) fn relin_digits(
    q: &[u64],
    p_bits: f64,
    log_scale: u32,
    fine_bits: f64,
) -> Vec<Range<usize>> {
    let log_delta = log_scale as f64;
    let lifts = log_delta.exp2() * 2.0 * SCALE_TOLERANCE >= 1.0;
    let headroom = if lifts { log_delta } else { 0.0 };
    coarse_digits(q, (p_bits + headroom - RELIN_MARGIN_BITS).max(fine_bits))
}

/// The coarsest partition of the limbs into consecutive digits of modulus
/// ≤ 2^budget and at most [`MAX_DOT_TERMS`] primes (what a basis converter
/// takes). Greedy from q_0 up: each cut as late as possible gives the
/// fewest digits, and a prefix of the chain gets the same cuts.
fn coarse_digits(q: &[u64], budget: f64) -> Vec<Range<usize>> {
    let mut digits: Vec<Range<usize>> = Vec::new();
    for i in 0..q.len() {
        match digits.last_mut() {
            Some(d) if d.len() < MAX_DOT_TERMS && log2_prod(&q[d.start..=i]) <= budget => {
                d.end = i + 1
            }
            _ => digits.push(i..i + 1),
        }
    }
    digits
}

/// The digits of one partition at one level and their ModUp converters.
#[derive(Clone, Debug)]
pub(crate) struct Digits {
    /// Limb ranges within 0..=ℓ, in order, covering every limb.
    pub ranges: Vec<Range<usize>>,
    /// One per digit: digit limbs → (other limbs of Q_ℓ, then P).
    pub modup: Vec<BasisConverter>,
}

/// Per-level constants for a ciphertext with limbs q_0..=q_ℓ.
#[derive(Clone, Debug)]
pub(crate) struct LevelCtx {
    /// q_0..q_ℓ followed by the special primes.
    pub qp_moduli: Vec<Modulus>,
    pub qp_plans: Vec<NttPlan>,
    /// Key-switching digits, indexed by [`Partition`].
    pub partitions: [Digits; 2],
    /// ModDown converter P → Q_ℓ.
    pub moddown: BasisConverter,
    /// P^{-1} mod q_i, i ≤ ℓ.
    pub p_inv: Vec<ShoupConst>,
    /// q_ℓ^{-1} mod q_i, i < ℓ (empty at level 0).
    pub rescale_inv: Vec<ShoupConst>,
    /// Rescaling converter {q_ℓ} → q_0..q_{ℓ−1} (None at level 0).
    pub rescale_conv: Option<BasisConverter>,
    /// Fused ModDown + rescale converter {q_ℓ} ∪ P → q_0..q_{ℓ−1} (None at level 0).
    pub moddown_rescale: Option<BasisConverter>,
    /// (q_ℓ·P)^{-1} mod q_i, i < ℓ (empty at level 0).
    pub qp_inv: Vec<ShoupConst>,
    /// P mod q_i, i ≤ ℓ (lifts a Q_ℓ polynomial to P·x over Q_ℓ ∪ P).
    pub p_mod_q: Vec<ShoupConst>,
    /// log2(Q_ℓ).
    pub log_q: f64,
}

impl LevelCtx {
    /// The digits of `partition` at this level.
    pub fn digits(&self, partition: Partition) -> &Digits {
        &self.partitions[partition as usize]
    }
}

/// The top-level digits truncated to limbs 0..=l, with their converters
/// (a key built over the top-level digits serves every level this way).
fn digits_at(l: usize, moduli: &[Modulus], qp: &[Modulus], top: &[Range<usize>]) -> Option<Digits> {
    let ranges: Vec<Range<usize>> = top
        .iter()
        .filter(|d| d.start <= l)
        .map(|d| d.start..d.end.min(l + 1))
        .collect();
    let modup = ranges
        .iter()
        .map(|d| {
            let to: Vec<Modulus> = qp
                .iter()
                .enumerate()
                .filter(|(k, _)| !d.contains(k))
                .map(|(_, m)| *m)
                .collect();
            BasisConverter::new(&moduli[d.clone()], &to)
        })
        .collect::<Option<Vec<_>>>()?;
    Some(Digits { ranges, modup })
}

/// The constants of level `l` (None only if two primes coincide);
/// `partitions` are the top-level digits, indexed by [`Partition`].
pub(crate) fn level_ctx(
    l: usize,
    moduli: &[Modulus],
    plans: &[NttPlan],
    limbs: usize,
    partitions: [&[Range<usize>]; 2],
) -> Option<LevelCtx> {
    let idx: Vec<usize> = (0..=l).chain(limbs..moduli.len()).collect();
    let qp_moduli: Vec<Modulus> = idx.iter().map(|&i| moduli[i]).collect();
    let qp_plans: Vec<NttPlan> = idx.iter().map(|&i| plans[i].clone()).collect();
    let [fine, relin] = partitions;
    let partitions = [
        digits_at(l, moduli, &qp_moduli, fine)?,
        digits_at(l, moduli, &qp_moduli, relin)?,
    ];
    let special = &moduli[limbs..];
    let moddown = BasisConverter::new(special, &moduli[..=l])?;
    let p_inv = moduli[..=l]
        .iter()
        .map(|m| {
            let prod = special.iter().fold(1, |a, s| m.mul(a, s.value()));
            m.inv(prod).map(|v| m.shoup(v))
        })
        .collect::<Option<Vec<_>>>()?;
    let rescale_inv = moduli[..l]
        .iter()
        .map(|m| m.inv(moduli[l].value()).map(|v| m.shoup(v)))
        .collect::<Option<Vec<_>>>()?;
    let p_prod = |m: &Modulus| special.iter().fold(1, |a, s| m.mul(a, s.value()));
    let p_mod_q = moduli[..=l].iter().map(|m| m.shoup(p_prod(m))).collect();
    let qp_inv = moduli[..l]
        .iter()
        .map(|m| {
            m.inv(m.mul(p_prod(m), moduli[l].value()))
                .map(|v| m.shoup(v))
        })
        .collect::<Option<Vec<_>>>()?;
    let (rescale_conv, moddown_rescale) = if l == 0 {
        (None, None)
    } else {
        let top: Vec<Modulus> = std::iter::once(moduli[l])
            .chain(special.iter().copied())
            .collect();
        (
            Some(BasisConverter::new(&moduli[l..=l], &moduli[..l])?),
            Some(BasisConverter::new(&top, &moduli[..l])?),
        )
    };
    let log_q = moduli[..=l].iter().map(|m| (m.value() as f64).log2()).sum();
    Some(LevelCtx {
        qp_moduli,
        qp_plans,
        partitions,
        moddown,
        p_inv,
        rescale_inv,
        rescale_conv,
        moddown_rescale,
        qp_inv,
        p_mod_q,
        log_q,
    })
}
