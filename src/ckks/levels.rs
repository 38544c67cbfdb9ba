//! Per-level constants of a parameter set: the limbs and NTT plans of
//! Q_ℓ ∪ P, key-switching digits and their basis converters, and the
//! rescaling and ModDown constants.

use crate::math::modular::{Modulus, ShoupConst};
use crate::math::ntt::NttPlan;
use crate::math::rns::BasisConverter;
use std::ops::Range;

/// Per-level constants for a ciphertext with limbs q_0..=q_ℓ.
#[derive(Clone, Debug)]
pub(crate) struct LevelCtx {
    /// q_0..q_ℓ followed by the special primes.
    pub qp_moduli: Vec<Modulus>,
    pub qp_plans: Vec<NttPlan>,
    /// Key-switching digits (limb ranges within 0..=ℓ).
    pub digits: Vec<Range<usize>>,
    /// ModUp converters, one per digit: digit limbs → (other limbs of Q_ℓ, then P).
    pub modup: Vec<BasisConverter>,
    /// ModDown converter P → Q_ℓ.
    pub moddown: BasisConverter,
    /// P^{-1} mod q_i, i ≤ ℓ.
    pub p_inv: Vec<ShoupConst>,
    /// q_ℓ^{-1} mod q_i, i < ℓ (empty at level 0).
    pub rescale_inv: Vec<ShoupConst>,
    /// log2(Q_ℓ).
    pub log_q: f64,
}

/// The constants of level `l` (None only if two primes coincide).
pub(crate) fn level_ctx(
    l: usize,
    moduli: &[Modulus],
    plans: &[NttPlan],
    limbs: usize,
    digits: &[Range<usize>],
) -> Option<LevelCtx> {
    let idx: Vec<usize> = (0..=l).chain(limbs..moduli.len()).collect();
    let qp_moduli: Vec<Modulus> = idx.iter().map(|&i| moduli[i]).collect();
    let qp_plans: Vec<NttPlan> = idx.iter().map(|&i| plans[i].clone()).collect();
    let digits: Vec<Range<usize>> = digits
        .iter()
        .filter(|d| d.start <= l)
        .map(|d| d.start..d.end.min(l + 1))
        .collect();
    let modup = digits
        .iter()
        .map(|d| {
            let to: Vec<Modulus> = qp_moduli
                .iter()
                .enumerate()
                .filter(|(k, _)| !d.contains(k))
                .map(|(_, m)| *m)
                .collect();
            BasisConverter::new(&moduli[d.clone()], &to)
        })
        .collect::<Option<Vec<_>>>()?;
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
    let log_q = moduli[..=l].iter().map(|m| (m.value() as f64).log2()).sum();
    Some(LevelCtx {
        qp_moduli,
        qp_plans,
        digits,
        modup,
        moddown,
        p_inv,
        rescale_inv,
        log_q,
    })
}
