//! Hybrid key switching (Han–Ki): decompose into digits (the partition the
//! key was built over: fine for Galois keys, coarse for the relinearization
//! key), ModUp each digit to Q_ℓ ∪ P by exact basis conversion, take the
//! inner product with the key, ModDown by P (rounding division).
//!
//! All digits are brought up before the inner product, so each output limb
//! is one pass summing every digit's product with a single reduction
//! ([`simd::dot_products`]); temporaries come from [`Scratch`].

use super::keys::KeySwitchKey;
use super::params::Params;
use crate::math::automorphism::Automorphism;
use crate::math::modular::ShoupConst;
use crate::math::ntt::NttPlan;
use crate::math::poly::{Ntt, RnsPoly};
use crate::math::rns::BasisConverter;
use crate::math::scratch::Scratch;
use crate::math::simd;

/// (k0, k1) over Q_ℓ with k0 + k1·s = d·s' + e_ks, for a key from s' to s.
pub(crate) fn key_switch(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
) -> [RnsPoly<Ntt>; 2] {
    let [a0, a1] = key_switch_ext(params, level, d, key);
    [
        mod_down(params, level, a0, None),
        mod_down(params, level, a1, None),
    ]
}

/// ModUp and the inner product with the key, before ModDown: (a0, a1) over
/// Q_ℓ ∪ P with a0 + a1·s = P·d·s' + P·e_ks (up to the ModUp overflow term).
pub(crate) fn key_switch_ext(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
) -> [RnsPoly<Ntt>; 2] {
    let lc = params.level(level);
    let part = lc.digits(key.partition);
    let n = params.n();
    let total = lc.qp_moduli.len();
    let mut d_coeff = Scratch::take(d.data().len());
    for ((limb, src), plan) in d_coeff
        .chunks_exact_mut(n)
        .zip(d.data().chunks_exact(n))
        .zip(params.q_plans(level))
    {
        plan.inv_into(limb, src);
    }
    // Digits of several primes are brought up first, by one basis
    // conversion each: ups[offsets[j]..] holds, in NTT form, the limbs
    // outside digit j (in limb order).
    let wide = |digit: &std::ops::Range<usize>| digit.len() > 1;
    let mut ups = Scratch::take(
        part.ranges
            .iter()
            .zip(&part.modup)
            .filter(|(digit, _)| wide(digit))
            .map(|(_, c)| c.to_len() * n)
            .sum(),
    );
    let mut offsets = Vec::with_capacity(part.ranges.len());
    let mut at = 0;
    for (digit, conv) in part.ranges.iter().zip(&part.modup) {
        offsets.push(at);
        if !wide(digit) {
            continue;
        }
        let buf = &mut ups[at..at + conv.to_len() * n];
        conv.convert(&d_coeff[digit.start * n..digit.end * n], buf);
        let outside = (0..total).filter(|k| !digit.contains(k));
        for (limb, k) in buf.chunks_exact_mut(n).zip(outside) {
            lc.qp_plans[k].fwd(limb);
        }
        at += conv.to_len() * n;
    }
    // Then limb by limb: single-prime digits are lifted to limb k and
    // transformed just before the inner product reads them (still in cache),
    // and the inner product with the key sums all digits at once.
    let mut slots = Scratch::take(part.ranges.len() * n);
    let [mut a0, mut a1] = [0, 1].map(|_| RnsPoly::<Ntt>::for_overwrite(n, total));
    for k in 0..total {
        let plan = &lc.qp_plans[k];
        for (slot, digit) in slots.chunks_exact_mut(n).zip(&part.ranges) {
            if !wide(digit) && !digit.contains(&k) {
                let q = lc.qp_moduli[digit.start].value();
                plan.fwd_lifted(slot, &d_coeff[digit.start * n..digit.end * n], q);
            }
        }
        let src: Vec<&[u64]> = part
            .ranges
            .iter()
            .zip(&offsets)
            .zip(slots.chunks_exact(n))
            .map(|((digit, &off), slot)| {
                if digit.contains(&k) {
                    d.limb(k)
                } else if !wide(digit) {
                    slot
                } else {
                    let t = if k < digit.start { k } else { k - digit.len() };
                    &ups[off + t * n..off + (t + 1) * n]
                }
            })
            .collect();
        let g = params.qp_global(level, k);
        let digits = &key.digits[..src.len()];
        let kb: Vec<&[u64]> = digits.iter().map(|[kb, _]| kb.limb(g)).collect();
        let ka: Vec<&[u64]> = digits.iter().map(|[_, ka]| ka.limb(g)).collect();
        simd::dot_products(
            [a0.limb_mut(k), a1.limb_mut(k)],
            &src,
            [&kb, &ka],
            &lc.qp_moduli[k],
        );
    }
    [a0, a1]
}

/// round((x + e)/P) over Q_ℓ for x over Q_ℓ ∪ P (NTT form) and an optional
/// small error e (signed coefficients, |e| < every prime) added over every limb first.
pub(crate) fn mod_down(
    params: &Params,
    level: usize,
    x: RnsPoly<Ntt>,
    e: Option<&[i64]>,
) -> RnsPoly<Ntt> {
    let lc = params.level(level);
    divide_round(&lc.qp_plans, x, level + 1, &lc.moddown, &lc.p_inv, e, None)
}

/// round(x/(q_ℓ·P)) over Q_{ℓ−1} for x over Q_ℓ ∪ P (NTT form): ModDown
/// and rescale with a single rounding. `None` at level 0.
pub(crate) fn mod_down_rescale(
    params: &Params,
    level: usize,
    x: RnsPoly<Ntt>,
) -> Option<RnsPoly<Ntt>> {
    let lc = params.level(level);
    let conv = lc.moddown_rescale.as_ref()?;
    Some(divide_round(
        &lc.qp_plans,
        x,
        level,
        conv,
        &lc.qp_inv,
        None,
        None,
    ))
}

/// round(x/q_ℓ) over Q_{ℓ−1} for x over Q_ℓ (NTT form). `None` at level 0.
pub(crate) fn rescale(params: &Params, level: usize, x: RnsPoly<Ntt>) -> Option<RnsPoly<Ntt>> {
    let lc = params.level(level);
    let conv = lc.rescale_conv.as_ref()?;
    Some(divide_round(
        params.q_plans(level),
        x,
        level,
        conv,
        &lc.rescale_inv,
        None,
        None,
    ))
}

/// σ(round(x/P) + c) over Q_ℓ for x over Q_ℓ ∪ P (NTT form): a
/// rotation's ModDown, with the addition of c (optional) and the
/// automorphism folded into its last pass.
pub(crate) fn mod_down_permuted(
    params: &Params,
    level: usize,
    x: RnsPoly<Ntt>,
    c: Option<&RnsPoly<Ntt>>,
    sigma: &Automorphism,
) -> RnsPoly<Ntt> {
    let lc = params.level(level);
    let finish = Finish { sigma, c };
    divide_round(
        &lc.qp_plans,
        x,
        level + 1,
        &lc.moddown,
        &lc.p_inv,
        None,
        Some(finish),
    )
}

/// What a rotation adds to ModDown's last pass.
struct Finish<'a> {
    sigma: &'a Automorphism,
    c: Option<&'a RnsPoly<Ntt>>,
}

/// Divides x (NTT form; limbs `kept..` are the divisor D's primes, `plans`
/// covers every limb) by D with rounding: x_i ← (x_i + e_i − [x + e]_D)·D^{-1}
/// over the first `kept` limbs, with [·]_D the centered residue modulo D,
/// brought to the kept limbs by `conv`; `d_inv[i]` = D^{-1} mod q_i. With
/// `finish`, the result also gains c and is permuted, written to a new
/// polynomial by the same pass.
fn divide_round(
    plans: &[NttPlan],
    mut x: RnsPoly<Ntt>,
    kept: usize,
    conv: &BasisConverter,
    d_inv: &[ShoupConst],
    e: Option<&[i64]>,
    finish: Option<Finish<'_>>,
) -> RnsPoly<Ntt> {
    let n = x.n();
    let (lo, hi) = x.data.split_at_mut(kept * n);
    for (limb, plan) in hi.chunks_exact_mut(n).zip(&plans[kept..]) {
        plan.inv(limb);
        if let Some(e) = e {
            let m = plan.modulus();
            limb.iter_mut()
                .zip(e)
                .for_each(|(v, &ei)| *v = m.add(*v, m.reduce_small(ei)));
        }
    }
    let mut delta = Scratch::take(kept * n);
    // A one-prime divisor D lifts inside the forward transform.
    let single = (hi.len() == n && e.is_none()).then(|| plans[kept].modulus().value());
    if single.is_none() {
        conv.convert(hi, &mut delta);
    }
    // Vector kernels permute by blocks; without them, finish afterwards.
    let fused = finish.as_ref().filter(|f| !f.sigma.blocks().is_empty());
    let mut out = fused.map(|_| RnsPoly::<Ntt>::for_overwrite(n, kept));
    for (i, ((xl, dl), (plan, &w))) in lo
        .chunks_exact_mut(n)
        .zip(delta.chunks_exact_mut(n))
        .zip(plans.iter().zip(d_inv))
        .enumerate()
    {
        let m = plan.modulus();
        match (e, single) {
            (Some(e), _) => {
                dl.iter_mut()
                    .zip(e)
                    .for_each(|(v, &ei)| *v = m.sub(m.reduce_small(ei), *v));
                plan.fwd(dl);
            }
            (None, Some(d)) => plan.fwd_lifted(dl, hi, d),
            (None, None) => plan.fwd(dl),
        }
        let add = e.is_some();
        match (&mut out, fused) {
            (Some(out), Some(f)) => {
                let (o, c) = (out.limb_mut(i), f.c.map(|c| c.limb(i)));
                let blocks = f.sigma.blocks();
                if add {
                    simd::combine_mul_shoup_permuted::<true>(o, xl, dl, c, m, w, blocks);
                } else {
                    simd::combine_mul_shoup_permuted::<false>(o, xl, dl, c, m, w, blocks);
                }
            }
            _ if add => simd::combine_mul_shoup_assign::<true>(xl, dl, m, w),
            _ => simd::combine_mul_shoup_assign::<false>(xl, dl, m, w),
        }
    }
    if let Some(out) = out {
        return out;
    }
    x.truncate(kept);
    match finish {
        Some(Finish { sigma, c }) => {
            if let Some(c) = c {
                x.add_assign(
                    c,
                    &plans[..kept]
                        .iter()
                        .map(|p| *p.modulus())
                        .collect::<Vec<_>>(),
                );
            }
            sigma.apply(&x)
        }
        None => x,
    }
}
