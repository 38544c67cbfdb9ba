//! Hybrid key switching (Han–Ki): decompose into digits of α limbs, ModUp
//! each digit to Q_ℓ ∪ P by exact basis conversion, take the inner product
//! with the key, ModDown by P (rounding division).

use super::keys::KeySwitchKey;
use super::params::Params;
use crate::math::poly::{Ntt, RnsPoly};

/// (k0, k1) over Q_ℓ with k0 + k1·s = d·s' + e_ks, for a key from s' to s.
pub(crate) fn key_switch(
    params: &Params,
    level: usize,
    d: &RnsPoly<Ntt>,
    key: &KeySwitchKey,
) -> [RnsPoly<Ntt>; 2] {
    let lc = params.level(level);
    let n = params.n();
    let total = lc.qp_moduli.len();
    let d_coeff = d.clone().into_coeff(params.q_plans(level));
    let mut acc = [
        RnsPoly::<Ntt>::zero(n, total),
        RnsPoly::<Ntt>::zero(n, total),
    ];
    let mut buf = vec![0u64; total * n];
    for (j, digit) in lc.digits.iter().enumerate() {
        let conv = &lc.modup[j];
        conv.convert(
            &d_coeff.data[digit.start * n..digit.end * n],
            &mut buf[..conv.to_len() * n],
        );
        let [kb, ka] = &key.digits[j];
        let mut t = 0;
        for k in 0..total {
            let g = params.qp_global(level, k);
            let plan = &lc.qp_plans[k];
            let src: &[u64] = if digit.contains(&k) {
                d.limb(k)
            } else {
                let s = &mut buf[t * n..(t + 1) * n];
                plan.fwd(s);
                t += 1;
                s
            };
            plan.mul_acc(acc[0].limb_mut(k), src, kb.limb(g));
            plan.mul_acc(acc[1].limb_mut(k), src, ka.limb(g));
        }
    }
    let [a0, a1] = acc;
    [
        mod_down(params, level, a0, None),
        mod_down(params, level, a1, None),
    ]
}

/// round((x + e)/P) over Q_ℓ for x over Q_ℓ ∪ P (NTT form) and an optional
/// small error e (signed coefficients) added over every limb first.
pub(crate) fn mod_down(
    params: &Params,
    level: usize,
    mut x: RnsPoly<Ntt>,
    e: Option<&[i64]>,
) -> RnsPoly<Ntt> {
    let lc = params.level(level);
    let n = params.n();
    let nq = level + 1;
    let mut p_part = x.data[nq * n..].to_vec();
    for (t, limb) in p_part.chunks_exact_mut(n).enumerate() {
        let plan = &lc.qp_plans[nq + t];
        plan.inv(limb);
        if let Some(e) = e {
            let m = plan.modulus();
            limb.iter_mut()
                .zip(e)
                .for_each(|(v, &ei)| *v = m.add(*v, m.reduce_i64(ei)));
        }
    }
    let mut conv = vec![0u64; nq * n];
    lc.moddown.convert(&p_part, &mut conv);
    for (i, delta) in conv.chunks_exact_mut(n).enumerate() {
        let plan = &lc.qp_plans[i];
        let m = plan.modulus();
        match e {
            Some(e) => delta
                .iter_mut()
                .zip(e)
                .for_each(|(v, &ei)| *v = m.sub(m.reduce_i64(ei), *v)),
            None => delta.iter_mut().for_each(|v| *v = m.neg(*v)),
        }
        plan.fwd(delta);
        let p_inv = lc.p_inv[i];
        for (xv, &dv) in x.limb_mut(i).iter_mut().zip(delta.iter()) {
            *xv = m.mul_shoup(m.add(*xv, dv), p_inv);
        }
    }
    x.truncate(nq);
    x
}
