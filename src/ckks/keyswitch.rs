//! Hybrid key switching (Han–Ki): decompose into digits (the partition the
//! key was built over: fine for Galois keys, coarse for the relinearization
//! key), ModUp each digit to Q_ℓ ∪ P by exact basis conversion, take the
//! inner product with the key, ModDown by P (rounding division).
//!
//! The inner product runs limb by limb ([`ModUp::dot_into`]): each output
//! limb is one pass summing every digit's product with a single reduction
//! ([`simd::dot_products`]); temporaries come from [`Scratch`]. A rotation
//! also divides and permutes each limb as soon as it is formed
//! ([`key_switch_permuted`]). Several rotations of one ciphertext share
//! one decomposition ([`key_switch_permuted_many`], a hoisted [`ModUp`]): σ
//! is applied after the key switch, so the digits do not depend on it.

use super::keys::KeySwitchKey;
use super::levels::Partition;
use super::params::Params;
use crate::math::automorphism::Automorphism;
use crate::math::modular::{Modulus, ShoupConst};
use crate::math::ntt::NttPlan;
use crate::math::par;
use crate::math::poly::{Coeff, Ntt, RnsPoly};
use crate::math::rns::BasisConverter;
use crate::math::scratch::Scratch;
use crate::math::simd;
use std::ops::Range;

/// (k0, k1) over Q_ℓ with k0 + k1·s = d·s' + e_ks, for a key from s' to s.
pub(crate) fn key_switch(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
) -> [RnsPoly<Ntt>; 2] {
    let [a0, a1] = key_switch_ext(params, level, d, key);
    let (k0, k1) = par::join(
        || mod_down(params, level, a0, None),
        || mod_down(params, level, a1, None),
    );
    [k0, k1]
}

/// ModUp and the inner product with the key, before ModDown: (a0, a1) over
/// Q_ℓ ∪ P with a0 + a1·s = P·d·s' + P·e_ks (up to the ModUp overflow term).
pub(crate) fn key_switch_ext(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
) -> [RnsPoly<Ntt>; 2] {
    let n = params.n();
    let total = params.level(level).qp_moduli.len();
    let up = ModUp::new(params, level, d, key.partition, false);
    let [mut a0, mut a1] = [0, 1].map(|_| RnsPoly::<Ntt>::for_overwrite(n, total));
    let limbs: Vec<_> = a0.data[..total * n]
        .chunks_exact_mut(n)
        .zip(a1.data[..total * n].chunks_exact_mut(n))
        .collect();
    par::for_each_item(limbs, |k, (x0, x1)| up.dot_into(key, k, [x0, x1]));
    [a0, a1]
}

/// (d0, d1) + KS(d2) over Q_ℓ — a relinearization — left in coefficient
/// form, for a consumer that wants coefficients (the trimmed wire form):
/// P·d_j is added to the inner product over Q_ℓ (it is 0 modulo P, so the
/// residue ModDown subtracts is unchanged), every limb of Q_ℓ ∪ P takes one
/// inverse transform, and the division by P runs on coefficients. Equal to
/// the NTT-form relinearization's coefficients, with four transforms per
/// part fewer than that followed by its inverse transform.
pub(crate) fn key_switch_into_coeff(
    params: &Params,
    level: usize,
    d: [&RnsPoly<Ntt>; 3],
    key: &KeySwitchKey,
) -> [RnsPoly<Coeff>; 2] {
    let lc = params.level(level);
    let (n, kept) = (params.n(), level + 1);
    let [a0, a1] = key_switch_ext(params, level, d[2], key);
    let parts = [(a0, d[0]), (a1, d[1])];
    parts.map(|(mut a, dj)| {
        for (k, acc) in a.data[..kept * n].chunks_exact_mut(n).enumerate() {
            simd::add_mul_shoup_assign(acc, dj.limb(k), &lc.qp_moduli[k], lc.p_mod_q[k]);
        }
        let mut x = a.into_coeff(&lc.qp_plans);
        let (lo, hi) = x.data.split_at_mut(kept * n);
        let hi = &hi[..(lc.qp_moduli.len() - kept) * n];
        let p0 = lc.qp_moduli[kept].value();
        let mut residue = DivisorResidue::new(hi, n, p0, &lc.moddown, kept, None);
        for (k, xl) in lo.chunks_exact_mut(n).enumerate() {
            let m = &lc.qp_moduli[k];
            simd::combine_mul_shoup_assign::<false>(xl, residue.coeff(k, m), m, lc.p_inv[k]);
        }
        x.truncate(kept);
        x
    })
}

/// σ(KS(d) + (c, 0)) over Q_ℓ for a key from s to σ⁻¹(s): a rotation's key
/// switch, ModDown, addition of c and automorphism, limb by limb. The
/// divisor P's limbs of the inner product come first (ModDown needs them in
/// coefficient form); then each limb of Q_ℓ is formed, divided and
/// permuted while it is still in cache.
pub(crate) fn key_switch_permuted(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
    c: &RnsPoly<Ntt>,
    sigma: &Automorphism,
) -> [RnsPoly<Ntt>; 2] {
    if sigma.blocks().is_empty() {
        return key_switch_permuted_small(params, level, d, key, c, sigma);
    }
    let up = ModUp::new(params, level, d, key.partition, false);
    key_switch_permuted_with(&up, key, c, sigma)
}

/// [`key_switch_permuted`] without the block form of σ (n < 8): switch,
/// divide, add and permute apart.
fn key_switch_permuted_small(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
    c: &RnsPoly<Ntt>,
    sigma: &Automorphism,
) -> [RnsPoly<Ntt>; 2] {
    let [mut k0, k1] = key_switch(params, level, d, key);
    k0.add_assign(c, params.q_moduli(level));
    [sigma.apply(&k0), sigma.apply(&k1)]
}

/// [`key_switch_permuted`] for every (key, σ) of `keys` (all over the
/// same partition), sharing one [`ModUp::hoisted`] decomposition of d:
/// each result is bit-identical to its own [`key_switch_permuted`].
pub(crate) fn key_switch_permuted_many(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    keys: &[(&KeySwitchKey, &Automorphism)],
    c: &RnsPoly<Ntt>,
) -> Vec<[RnsPoly<Ntt>; 2]> {
    let Some(&(first, _)) = keys.first() else {
        return Vec::new();
    };
    if keys.iter().any(|(_, sigma)| sigma.blocks().is_empty()) {
        return keys
            .iter()
            .map(|&(key, sigma)| key_switch_permuted_small(params, level, d, key, c, sigma))
            .collect();
    }
    debug_assert!(keys.iter().all(|(k, _)| k.partition == first.partition));
    let up = ModUp::new(params, level, d, first.partition, true);
    keys.iter()
        .map(|&(key, sigma)| key_switch_permuted_with(&up, key, c, sigma))
        .collect()
}

/// The body of [`key_switch_permuted`] on a decomposition `up` of d
/// (σ has a block form).
fn key_switch_permuted_with(
    up: &ModUp<'_>,
    key: &KeySwitchKey,
    c: &RnsPoly<Ntt>,
    sigma: &Automorphism,
) -> [RnsPoly<Ntt>; 2] {
    let (params, level) = (up.params, up.level);
    let blocks = sigma.blocks();
    let lc = params.level(level);
    let (n, kept, total) = (params.n(), level + 1, lc.qp_moduli.len());
    let specials = (total - kept) * n;
    let mut top = [Scratch::take(specials), Scratch::take(specials)];
    for k in kept..total {
        let at = (k - kept) * n..(k - kept + 1) * n;
        let [t0, t1] = &mut top;
        up.dot_into(key, k, [&mut t0[at.clone()], &mut t1[at]]);
    }
    let inv_top = |t: &mut Scratch| {
        for (limb, plan) in t.chunks_exact_mut(n).zip(&lc.qp_plans[kept..]) {
            plan.inv(limb);
        }
    };
    let [t0, t1] = &mut top;
    par::join(|| inv_top(t0), || inv_top(t1));
    let [mut r0, mut r1] = top
        .each_ref()
        .map(|t| DivisorResidue::new(t, n, lc.qp_moduli[kept].value(), &lc.moddown, kept, None));
    let mut out = [0, 1].map(|_| RnsPoly::<Ntt>::for_overwrite(n, kept));
    let [mut x0, mut x1] = [Scratch::take(n), Scratch::take(n)];
    for k in 0..kept {
        up.dot_into(key, k, [&mut x0[..], &mut x1[..]]);
        let plan = &lc.qp_plans[k];
        let (m, w) = (plan.modulus(), lc.p_inv[k]);
        let [o0, o1] = &mut out;
        let c = Some(c.limb(k));
        let (x0, x1, r0, r1) = (&x0, &x1, &mut r0, &mut r1);
        par::join(
            || {
                simd::combine_mul_shoup_permuted(
                    o0.limb_mut(k),
                    x0,
                    r0.ntt(k, plan),
                    c,
                    m,
                    w,
                    blocks,
                )
            },
            || {
                simd::combine_mul_shoup_permuted(
                    o1.limb_mut(k),
                    x1,
                    r1.ntt(k, plan),
                    None,
                    m,
                    w,
                    blocks,
                )
            },
        );
    }
    out
}

/// c1 brought up to Q_ℓ ∪ P digit by digit, for the inner product with a
/// key one limb at a time ([`ModUp::dot_into`]). It depends on the key's
/// partition only, so one serves every key over that partition.
struct ModUp<'a> {
    params: &'a Params,
    level: usize,
    d: &'a RnsPoly<Ntt>,
    partition: Partition,
    /// d in coefficient form (every limb of Q_ℓ).
    d_coeff: Scratch,
    /// Digits brought up ahead of time (by one basis conversion each for
    /// several primes; every single-prime digit too when hoisted):
    /// ups[offsets[j]..] holds, in NTT form, the limbs outside digit j.
    ups: Scratch,
    offsets: Vec<usize>,
    /// Whether single-prime digits are in `ups` (hoisted, for several
    /// keys) rather than lifted limb by limb in [`ModUp::dot_into`] (one
    /// key).
    hoisted: bool,
}

impl<'a> ModUp<'a> {
    /// The decomposition of d over `partition`; `hoisted` lifts every
    /// digit up front (once for several keys) instead of limb by limb
    /// inside [`ModUp::dot_into`] (cache-friendlier for a single key).
    fn new(
        params: &'a Params,
        level: usize,
        d: &'a RnsPoly<Ntt>,
        partition: Partition,
        hoisted: bool,
    ) -> Self {
        let lc = params.level(level);
        let part = lc.digits(partition);
        let (n, total) = (params.n(), lc.qp_moduli.len());
        let mut d_coeff = Scratch::take(d.data().len());
        let plans = params.q_plans(level);
        par::for_each_limb(&mut d_coeff, n, |i, limb| {
            plans[i].inv_into(limb, d.limb(i))
        });
        let ahead = |digit: &Range<usize>| hoisted || digit.len() > 1;
        let mut ups = Scratch::take(
            part.ranges
                .iter()
                .zip(&part.modup)
                .filter(|(digit, _)| ahead(digit))
                .map(|(_, c)| c.to_len() * n)
                .sum(),
        );
        let mut offsets = Vec::with_capacity(part.ranges.len());
        let mut at = 0;
        for (digit, conv) in part.ranges.iter().zip(&part.modup) {
            offsets.push(at);
            if !ahead(digit) {
                continue;
            }
            let buf = &mut ups[at..at + conv.to_len() * n];
            let outside: Vec<usize> = (0..total).filter(|k| !digit.contains(k)).collect();
            let src = &d_coeff[digit.start * n..digit.end * n];
            if digit.len() == 1 {
                // The same lift-and-transform dot_into does per limb.
                let q = lc.qp_moduli[digit.start].value();
                par::for_each_limb(buf, n, |i, limb| {
                    lc.qp_plans[outside[i]].fwd_lifted(limb, src, q)
                });
            } else {
                conv.convert(src, buf);
                par::for_each_limb(buf, n, |i, limb| lc.qp_plans[outside[i]].fwd(limb));
            }
            at += conv.to_len() * n;
        }
        ModUp {
            params,
            level,
            d,
            partition,
            d_coeff,
            ups,
            offsets,
            hoisted,
        }
    }

    /// Limb k of the inner product with `key` (over this partition),
    /// (a0, a1) into `out`: single-prime digits not yet lifted are lifted
    /// to limb k and transformed just before it reads them (still in
    /// cache, in this thread's scratch), and all digits are summed at once.
    /// Limbs are independent: any number may run at once.
    fn dot_into(&self, key: &KeySwitchKey, k: usize, out: [&mut [u64]; 2]) {
        debug_assert!(key.partition == self.partition);
        let lc = self.params.level(self.level);
        let part = lc.digits(self.partition);
        let n = self.params.n();
        let plan = &lc.qp_plans[k];
        let mut slots = Scratch::take(if self.hoisted {
            0
        } else {
            part.ranges.len() * n
        });
        if !self.hoisted {
            for (slot, digit) in slots.chunks_exact_mut(n).zip(&part.ranges) {
                if digit.len() == 1 && !digit.contains(&k) {
                    let q = lc.qp_moduli[digit.start].value();
                    plan.fwd_lifted(slot, &self.d_coeff[digit.start * n..digit.end * n], q);
                }
            }
        }
        let mut slots = slots.chunks_exact(n);
        let src: Vec<&[u64]> = part
            .ranges
            .iter()
            .zip(&self.offsets)
            .map(|(digit, &off)| {
                let slot = if self.hoisted { None } else { slots.next() };
                if digit.contains(&k) {
                    self.d.limb(k)
                } else if let Some(slot) = slot.filter(|_| digit.len() == 1) {
                    slot
                } else {
                    let t = if k < digit.start { k } else { k - digit.len() };
                    &self.ups[off + t * n..off + (t + 1) * n]
                }
            })
            .collect();
        let g = self.params.qp_global(self.level, k);
        let digits = &key.digits[..src.len()];
        let kb: Vec<&[u64]> = digits.iter().map(|[kb, _]| kb.limb(g)).collect();
        let ka: Vec<&[u64]> = digits.iter().map(|[_, ka]| ka.limb(g)).collect();
        simd::dot_products(out, &src, [&kb, &ka], &lc.qp_moduli[k]);
    }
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
    divide_round(&lc.qp_plans, x, level + 1, &lc.moddown, &lc.p_inv, e)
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
    Some(divide_round(&lc.qp_plans, x, level, conv, &lc.qp_inv, None))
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
    ))
}

/// Divides x (NTT form; limbs `kept..` are the divisor D's primes, `plans`
/// covers every limb) by D with rounding: x_i ← (x_i + e_i − [x + e]_D)·D^{-1}
/// over the first `kept` limbs, with [·]_D the centered residue modulo D,
/// brought to the kept limbs by `conv`; `d_inv[i]` = D^{-1} mod q_i.
fn divide_round(
    plans: &[NttPlan],
    mut x: RnsPoly<Ntt>,
    kept: usize,
    conv: &BasisConverter,
    d_inv: &[ShoupConst],
    e: Option<&[i64]>,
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
    let mut residue = DivisorResidue::new(hi, n, plans[kept].modulus().value(), conv, kept, e);
    for (k, (xl, (plan, &w))) in lo
        .chunks_exact_mut(n)
        .zip(plans.iter().zip(d_inv))
        .enumerate()
    {
        simd::combine_mul_shoup_assign::<false>(xl, residue.ntt(k, plan), plan.modulus(), w);
    }
    x.truncate(kept);
    x
}

/// What ModDown subtracts before multiplying by D^{-1}: [x + e]_D − e for
/// the divisor D's limbs of x (coefficient form, e already added), brought
/// to each kept limb in NTT form on demand. A one-prime D (and no e) lifts
/// inside each limb's forward transform; otherwise every kept limb is
/// converted at once up front.
struct DivisorResidue<'a> {
    top: &'a [u64],
    /// Words per limb.
    n: usize,
    /// D, when it is one prime and there is no e.
    single: Option<u64>,
    e: Option<&'a [i64]>,
    /// One limb (single) or every kept limb (converted).
    buf: Scratch,
}

impl<'a> DivisorResidue<'a> {
    /// `d0` is D's first prime; `conv` brings D's limbs (of n words each)
    /// to the kept ones.
    fn new(
        top: &'a [u64],
        n: usize,
        d0: u64,
        conv: &BasisConverter,
        kept: usize,
        e: Option<&'a [i64]>,
    ) -> Self {
        let single = (top.len() == n && e.is_none()).then_some(d0);
        let mut buf = Scratch::take(if single.is_some() { n } else { kept * n });
        if single.is_none() {
            conv.convert(top, &mut buf);
        }
        DivisorResidue {
            top,
            n,
            single,
            e,
            buf,
        }
    }

    /// Limb k of the residue in coefficient form (modulo `m`, limb k's
    /// prime), for a division on coefficients; no e.
    fn coeff(&mut self, k: usize, m: &Modulus) -> &[u64] {
        debug_assert!(self.e.is_none());
        if let Some(d) = self.single {
            simd::lift_centered(&mut self.buf, self.top, d, m);
            return &self.buf;
        }
        &self.buf[k * self.n..(k + 1) * self.n]
    }

    /// Limb k of the residue in NTT form (through `plan`, limb k's).
    fn ntt(&mut self, k: usize, plan: &NttPlan) -> &[u64] {
        let n = plan.n();
        if let Some(d) = self.single {
            plan.fwd_lifted(&mut self.buf, self.top, d);
            return &self.buf;
        }
        let limb = &mut self.buf[k * n..(k + 1) * n];
        if let Some(e) = self.e {
            let m = plan.modulus();
            limb.iter_mut()
                .zip(e)
                .for_each(|(v, &ei)| *v = m.sub(*v, m.reduce_small(ei)));
        }
        plan.fwd(limb);
        limb
    }
}
