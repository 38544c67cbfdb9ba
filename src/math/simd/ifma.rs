//! AVX-512 IFMA (52-bit multiply-add) versions of some kernels: Shoup
//! multiplication in radix 2^52 for moduli below 2^50, and inner products
//! accumulated in 52-bit limbs. Each requires AVX-512 F, DQ and IFMA, and
//! like [`super::avx512`] returns how many leading coefficients it handled.

use super::avx512::{
    ByConst, LANES, VShoup, add_mod, common_len, load, reduce_once, splat, store, sub_mod,
};
use crate::math::modular::{Modulus, ShoupConst};
use core::arch::x86_64::*;

/// Calls `$f::<T, K>` with K = `$k` (1 to [`super::DOT_PRODUCT_CHUNK`]),
/// so the loop over the terms unrolls and every operand's pointer stays in
/// a register; other term counts are left to the caller's fallback (0).
macro_rules! by_terms {
    ($k:expr, $f:ident::<$t:ident>($($arg:expr),*)) => {
        match $k {
            1 => $f::<$t, 1>($($arg),*),
            2 => $f::<$t, 2>($($arg),*),
            3 => $f::<$t, 3>($($arg),*),
            4 => $f::<$t, 4>($($arg),*),
            5 => $f::<$t, 5>($($arg),*),
            6 => $f::<$t, 6>($($arg),*),
            7 => $f::<$t, 7>($($arg),*),
            8 => $f::<$t, 8>($($arg),*),
            _ => 0,
        }
    };
}

/// An inner product's operands as raw pointers, with the vector-aligned
/// length every one of them covers: the kernels check bounds once per call
/// instead of once per load.
struct DotOperands<const T: usize, const K: usize> {
    a: [*const u64; K],
    b: [[*const u64; K]; T],
    out: [*mut u64; T],
    end: usize,
}

impl<const T: usize, const K: usize> DotOperands<T, K> {
    /// `a` and every `b[t]` hold exactly K slices (the dispatcher's match).
    fn new(out: &mut [&mut [u64]; T], a: &[&[u64]], b: &[&[&[u64]]; T]) -> Self {
        let len = common_len(out, a, b);
        DotOperands {
            a: std::array::from_fn(|j| a[j].as_ptr()),
            b: std::array::from_fn(|t| std::array::from_fn(|j| b[t][j].as_ptr())),
            out: std::array::from_fn(|t| out[t].as_mut_ptr()),
            end: len - len % LANES,
        }
    }

    /// Lanes c..c + 8 of `a[j]` and of `b[t][j]`, for c + 8 ≤ `end`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn load(&self, t: Option<usize>, j: usize, c: usize) -> __m512i {
        debug_assert!(c + LANES <= self.end);
        let ptr = t.map_or(self.a[j], |t| self.b[t][j]);
        // SAFETY: every operand holds at least `end` ≥ c + 8 words (`new`).
        unsafe { _mm512_loadu_si512(ptr.add(c).cast()) }
    }

    /// Writes lanes c..c + 8 of output t, for c + 8 ≤ `end`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn store(&self, t: usize, c: usize, v: __m512i) {
        debug_assert!(c + LANES <= self.end);
        // SAFETY: as in `load`; the outputs are distinct `&mut` slices.
        unsafe { _mm512_storeu_si512(self.out[t].add(c).cast(), v) }
    }
}

/// [`dot_products`] for p < 2^50 with AVX-512 IFMA: the 52-bit halves of
/// each product are accumulated by `madd52lo`/`madd52hi` directly; the sum
/// t·2^52 + l is reduced as t·(2^52 mod p) + l with the two Shoup
/// quotients subtracted together.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn dot_products_ifma<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    by_terms!(a.len(), narrow_dot::<T>(out, a, b, m))
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
fn narrow_dot<const T: usize, const K: usize>(
    mut out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    let ops = DotOperands::<T, K>::new(&mut out, a, &b);
    let (r52, one) = (VShoup52::new(m, 1 << 52), VShoup52::new(m, 1));
    let (vc52, vc52_s, vone_s) = (r52.w, r52.w_shoup, one.w_shoup);
    let (vp, mask52, zero) = (r52.p, splat((1 << 52) - 1), _mm512_setzero_si512());
    for c in (0..ops.end).step_by(LANES) {
        let mut acc = [[zero; 2]; T];
        for j in 0..K {
            let x = ops.load(None, j, c);
            for (t, acc_t) in acc.iter_mut().enumerate() {
                let y = ops.load(Some(t), j, c);
                acc_t[0] = _mm512_madd52lo_epu64(acc_t[0], x, y);
                acc_t[1] = _mm512_madd52hi_epu64(acc_t[1], x, y);
            }
        }
        for (t, [lo, hi]) in acc.into_iter().enumerate() {
            // value = t·2^52 + l with t < 2^52, l < 2^52.
            let th = _mm512_add_epi64(hi, _mm512_srli_epi64::<52>(lo));
            let l = _mm512_and_si512(lo, mask52);
            // t·c52 + l − (qt + ql)·p: both Shoup remainders at once, in
            // [0, 4p) (< 2^52), so exact modulo 2^52.
            // (The two quotients side by side: a shorter dependency chain.)
            let q = _mm512_add_epi64(
                _mm512_madd52hi_epu64(zero, th, vc52_s),
                _mm512_madd52hi_epu64(zero, l, vone_s),
            );
            let s = _mm512_sub_epi64(
                _mm512_madd52lo_epu64(l, th, vc52),
                _mm512_madd52lo_epu64(zero, q, vp),
            );
            let s = _mm512_and_si512(s, mask52);
            let r = reduce_once(reduce_once(s, _mm512_slli_epi64::<1>(vp)), vp);
            ops.store(t, c, r);
        }
    }
    ops.end
}

/// Multiplication by one constant modulo b, by the cheapest exact route for
/// operands below a known bound (a source modulus): 52-bit Shoup when both
/// the operand and b fit, [`VShoup52::mul_lazy_wide`] when only the operand does, else
/// the 64-bit kernel's. Chosen once per term, outside the loops.
#[derive(Clone, Copy)]
enum ConstMul {
    Narrow(VShoup52),
    Wide52(VShoup52),
    Wide64(VShoup),
}

impl ConstMul {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn new(b: &Modulus, w: ShoupConst, bound: u64) -> Self {
        match (bound <= 1 << 52, b.value() < super::IFMA_MODULUS) {
            (true, true) => ConstMul::Narrow(VShoup52::new(b, w.w)),
            (true, false) => ConstMul::Wide52(VShoup52::new(b, w.w)),
            (false, _) => ConstMul::Wide64(VShoup::new(b, w)),
        }
    }

    /// x·w mod b in [0, b), for x below the bound.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn mul(&self, x: __m512i) -> __m512i {
        match self {
            ConstMul::Narrow(s) => s.mul(x),
            ConstMul::Wide52(s) => reduce_once(s.mul_lazy_wide(x), s.p),
            ConstMul::Wide64(s) => s.mul(x),
        }
    }
}

/// One [`ConstMul`] per term i < k (the rest unused), for b_i = `moduli(i)`
/// and operands below `bound(i)`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
fn const_muls<'m>(
    k: usize,
    w: &[ShoupConst],
    moduli: impl Fn(usize) -> &'m Modulus,
    bound: impl Fn(usize) -> u64,
) -> [ConstMul; super::MAX_DOT_TERMS] {
    let mut ms = [ConstMul::Wide64(VShoup::new(moduli(0), w[0])); super::MAX_DOT_TERMS];
    for (i, m) in ms.iter_mut().enumerate().take(k) {
        *m = ConstMul::new(moduli(i), w[i], bound(i));
    }
    ms
}

/// [`super::scale_and_count`] with IFMA quotients where the source fits.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn scale_and_count_ifma(
    x: &[u64],
    n: usize,
    from: &[Modulus],
    w: &[ShoupConst],
    inv: &[f64],
    y: &mut [u64],
    v: &mut [u64],
) -> usize {
    let end = n - n % LANES;
    let k = from
        .len()
        .min(w.len())
        .min(inv.len())
        .min(super::MAX_DOT_TERMS);
    if k == 0 {
        return 0;
    }
    let ms = const_muls(k, w, |i| &from[i], |i| from[i].value());
    for c in (0..end).step_by(LANES) {
        let mut f = _mm512_setzero_pd();
        for (i, (m, &qi)) in ms[..k].iter().zip(inv).enumerate() {
            let yv = m.mul(load(x, i * n + c));
            store(y, i * n + c, yv);
            f = _mm512_add_pd(f, _mm512_mul_pd(_mm512_cvtepu64_pd(yv), _mm512_set1_pd(qi)));
        }
        let r = _mm512_cvt_roundpd_epu64::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(f);
        store(v, c, r);
    }
    end
}

/// [`super::dot_sub`] with IFMA quotients for the terms whose source fits.
#[allow(clippy::too_many_arguments)] // mirrors the dispatcher
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn dot_sub_ifma(
    out: &mut [u64],
    y: &[u64],
    n: usize,
    w: &[ShoupConst],
    vq: &[u64; 16],
    v: &[u64],
    b: &Modulus,
    from: &[Modulus],
) -> usize {
    let end = n.min(out.len()) - n.min(out.len()) % LANES;
    let p = splat(b.value());
    let (vq_lo, vq_hi) = (load(vq, 0), load(vq, 8));
    let k = w.len().min(from.len()).min(super::MAX_DOT_TERMS);
    if k == 0 {
        return 0;
    }
    let ms = const_muls(k, w, |_| b, |i| from[i].value());
    for c in (0..end).step_by(LANES) {
        let mut acc = _mm512_setzero_si512();
        for (i, m) in ms[..k].iter().enumerate() {
            acc = add_mod(acc, m.mul(load(y, i * n + c)), p);
        }
        let t = _mm512_permutex2var_epi64(vq_lo, load(v, c), vq_hi);
        store(out, c, sub_mod(acc, t, p));
    }
    end
}

/// A Shoup constant in 52-bit form (w' = floor(w·2^52/p)), for IFMA
/// multiplication of values < 2^52: modulo p < 2^50 entirely by
/// multiply-adds, modulo wider p with the remainder from 64-bit multiplies.
#[derive(Clone, Copy)]
struct VShoup52 {
    w: __m512i,
    w_shoup: __m512i,
    p: __m512i,
}

impl VShoup52 {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn new(m: &Modulus, w: u64) -> Self {
        let p = m.value();
        let w = w % p;
        VShoup52 {
            w: splat(w),
            w_shoup: splat((((w as u128) << 52) / p as u128) as u64),
            p: splat(p),
        }
    }

    /// (x · w) mod p in [0, 2p) for x < 2^52: the quotient estimate is off
    /// by at most one, so the remainder is exact modulo 2^52.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn mul_lazy(&self, x: __m512i) -> __m512i {
        let zero = _mm512_setzero_si512();
        let q = _mm512_madd52hi_epu64(zero, x, self.w_shoup);
        let r = _mm512_sub_epi64(
            _mm512_madd52lo_epu64(zero, x, self.w),
            _mm512_madd52lo_epu64(zero, q, self.p),
        );
        _mm512_and_si512(r, splat((1 << 52) - 1))
    }

    /// (x · w) mod p for x < 2^52.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn mul(&self, x: __m512i) -> __m512i {
        reduce_once(self.mul_lazy(x), self.p)
    }

    /// (x · w) mod p in [0, 2p) for x < 2^52 and any p < 2^62: the same
    /// one-multiply-add quotient, the remainder from two 64-bit multiplies.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    fn mul_lazy_wide(&self, x: __m512i) -> __m512i {
        let q = _mm512_madd52hi_epu64(_mm512_setzero_si512(), x, self.w_shoup);
        _mm512_sub_epi64(_mm512_mullo_epi64(x, self.w), _mm512_mullo_epi64(q, self.p))
    }
}

/// [`ByConst`] with the 52-bit Shoup product (p < 2^50, operands < 2^52).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
fn by_shoup52(m: &Modulus, w: ShoupConst) -> ByConst<impl Fn(__m512i) -> __m512i> {
    let s = VShoup52::new(m, w.w);
    ByConst {
        p: s.p,
        mul: move |x| s.mul(x),
    }
}

/// [`mul_shoup_assign`] for p < 2^50 and x < 2^52, with IFMA.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn mul_shoup_assign_ifma(x: &mut [u64], m: &Modulus, w: ShoupConst) -> usize {
    by_shoup52(m, w).mul_assign(x)
}

/// [`add_mul_shoup_assign`] for p < 2^50 and y < 2^52, with IFMA.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn add_mul_shoup_assign_ifma(
    acc: &mut [u64],
    y: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    by_shoup52(m, w).add_mul_assign(acc, y)
}

/// [`combine_mul_shoup_assign`] for p < 2^50, with IFMA.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn combine_mul_shoup_assign_ifma<const ADD: bool>(
    x: &mut [u64],
    d: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    by_shoup52(m, w).combine_assign::<ADD>(x, d)
}

/// [`super::combine_mul_shoup_permuted`] for p < 2^50, with IFMA.
#[allow(clippy::too_many_arguments)] // mirrors the dispatcher
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn combine_mul_shoup_permuted_ifma(
    out: &mut [u64],
    x: &[u64],
    d: &[u64],
    c: Option<&[u64]>,
    m: &Modulus,
    w: ShoupConst,
    blocks: &[(u32, [u8; 8])],
) -> usize {
    by_shoup52(m, w).combine_permuted(out, x, d, c, blocks)
}

/// [`lift_centered`] for b < 2^50 and x < 2^62, with IFMA: by
/// [`FoldedLift`] where (q, b) fold, otherwise x1·2^52 + x0 reduces as
/// x1·(2^52 mod b) + x0·1, two 52-bit Shoup products.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn lift_centered_ifma(out: &mut [u64], x: &[u64], q: u64, b: &Modulus) -> usize {
    if let Some(f) = FoldedLift::new(q, b.value()) {
        return lift_centered_folded(out, x, &f, b);
    }
    let (top, one) = (VShoup52::new(b, 1 << 52), VShoup52::new(b, 1));
    let (half, qb) = (splat(q / 2), splat(b.reduce(q)));
    let two_b = _mm512_slli_epi64::<1>(one.p);
    let len = out.len().min(x.len());
    let end = len - len % LANES;
    for i in (0..end).step_by(LANES) {
        let xv = load(x, i);
        let big = _mm512_cmpgt_epu64_mask(xv, half);
        let s = _mm512_add_epi64(
            top.mul_lazy(_mm512_srli_epi64::<52>(xv)),
            // mul_lazy's multiply-adds read bits 0..52 of x only: no mask.
            one.mul_lazy(xv),
        );
        let r = reduce_once(reduce_once(s, two_b), one.p);
        store(out, i, sub_mod(r, _mm512_maskz_mov_epi64(big, qb), one.p));
    }
    end
}

/// [`lift_centered_ifma`] by a [`FoldedLift`].
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
fn lift_centered_folded(out: &mut [u64], x: &[u64], f: &FoldedLift, b: &Modulus) -> usize {
    let (vb, qb) = (splat(b.value()), splat(f.q % b.value()));
    let len = out.len().min(x.len());
    let end = len - len % LANES;
    for i in (0..end).step_by(LANES) {
        let (r, big) = f.partial(load(x, i));
        let r = reduce_once(r, vb);
        store(out, i, sub_mod(r, _mm512_maskz_mov_epi64(big, qb), vb));
    }
    end
}

/// The centered lift of residues x < q to a prime b < 2^50 by one fold and
/// one Shoup step, for the (q, b) where x = x1·2^51 + x0 folds to
/// s = x0 + x1·(2^51 mod b) < 2^52 with the product below 2^51 — as for a
/// 60-bit prime brought to a 41-bit one.
#[derive(Clone, Copy)]
pub(crate) struct FoldedLift {
    q: u64,
    b: u64,
    c51: u64,
}

impl FoldedLift {
    /// `None` unless b < 2^50, q < 2^62 and (q >> 51)·(2^51 mod b) < 2^51.
    pub(crate) fn new(q: u64, b: u64) -> Option<Self> {
        if b >= 1 << 50 || q >= 1 << 62 {
            return None;
        }
        let c51 = (1u64 << 51) % b;
        (((q >> 51) as u128) * (c51 as u128) < 1 << 51).then_some(FoldedLift { q, b, c51 })
    }

    /// The source modulus q.
    pub(crate) fn q(&self) -> u64 {
        self.q
    }

    /// (r, big) for x < q: r ≡ x (mod b) in [0, 2b), and the lanes where
    /// x > q/2, whose centered residue is x − q.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
    pub(crate) fn partial(&self, x: __m512i) -> (__m512i, __mmask8) {
        let zero = _mm512_setzero_si512();
        let s = _mm512_madd52lo_epu64(
            _mm512_and_si512(x, splat((1 << 51) - 1)),
            _mm512_srli_epi64::<51>(x),
            splat(self.c51),
        );
        // Shoup by 1: q' = ⌊s·⌊2^52/b⌋/2^52⌋ is at most one short, and
        // q'·b ≤ s < 2^52, so the low half of the product is the product.
        let qs = _mm512_madd52hi_epu64(zero, s, splat((1u64 << 52) / self.b));
        let r = _mm512_sub_epi64(s, _mm512_madd52lo_epu64(zero, qs, splat(self.b)));
        (r, _mm512_cmpgt_epu64_mask(x, splat(self.q / 2)))
    }
}

/// [`dot_products`] for 2^50 ≤ p < 2^62 with IFMA: operands split as
/// x = x1·2^52 + x0 (x1 < 2^10), each product accumulated in radix 2^52
/// (A0 + A1·2^52 + A2·2^104) by seven multiply-adds instead of four 32-bit
/// multiplies plus carry handling. The sum is reduced in the same radix:
/// with carries folded up (A0, A1 < 2^52), it is A0 + A1·(2^52 mod p) +
/// A2·(2^104 mod p), the two products with one summed Shoup quotient.
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
pub(super) fn dot_products_ifma_wide<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    by_terms!(a.len(), wide_dot::<T>(out, a, b, m))
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512ifma")]
fn wide_dot<const T: usize, const K: usize>(
    mut out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    let ops = DotOperands::<T, K>::new(&mut out, a, &b);
    let p = m.value();
    let r52 = VShoup52::new(m, ((1u128 << 52) % p as u128) as u64);
    let r104 = VShoup52::new(m, ((1u128 << 104) % p as u128) as u64);
    let (vc52, vc52_s, vc104, vc104_s) = (r52.w, r52.w_shoup, r104.w, r104.w_shoup);
    let (vp, two_p, four_p, mask52) = (r52.p, splat(2 * p), splat(4 * p), splat((1 << 52) - 1));
    let zero = _mm512_setzero_si512();
    // The multiply-adds read only bits 0..52 of their operands, so the low
    // half of the split is the word itself: no mask.
    let split = |v: __m512i| (v, _mm512_srli_epi64::<52>(v));
    for c in (0..ops.end).step_by(LANES) {
        let mut acc = [[zero; 3]; T];
        for j in 0..K {
            let (x0, x1) = split(ops.load(None, j, c));
            for (t, [a0, a1, a2]) in acc.iter_mut().enumerate() {
                let (y0, y1) = split(ops.load(Some(t), j, c));
                *a0 = _mm512_madd52lo_epu64(*a0, x0, y0);
                *a1 = _mm512_madd52hi_epu64(*a1, x0, y0);
                *a1 = _mm512_madd52lo_epu64(*a1, x0, y1);
                *a1 = _mm512_madd52lo_epu64(*a1, x1, y0);
                *a2 = _mm512_madd52hi_epu64(*a2, x0, y1);
                *a2 = _mm512_madd52hi_epu64(*a2, x1, y0);
                *a2 = _mm512_madd52lo_epu64(*a2, x1, y1);
            }
        }
        for (t, [a0, a1, a2]) in acc.into_iter().enumerate() {
            // At most 8 terms: A0 < 2^55, A1 < 2^57, A2 < 2^25, so the
            // carries fit and A0, A1 end below 2^52.
            let a1 = _mm512_add_epi64(a1, _mm512_srli_epi64::<52>(a0));
            let a2 = _mm512_add_epi64(a2, _mm512_srli_epi64::<52>(a1));
            let (a0, a1) = (_mm512_and_si512(a0, mask52), _mm512_and_si512(a1, mask52));
            // Each 52-bit Shoup quotient is at most one short, so
            // A1·c52 + A2·c104 − (q1 + q2)·p lies in [0, 4p), exact modulo
            // 2^64; adding A0 < 2^52 ≤ 4p stays below 8p.
            let q = _mm512_add_epi64(
                _mm512_madd52hi_epu64(zero, a1, vc52_s),
                _mm512_madd52hi_epu64(zero, a2, vc104_s),
            );
            let s = _mm512_add_epi64(
                _mm512_mullo_epi64(a1, vc52),
                _mm512_sub_epi64(_mm512_mullo_epi64(a2, vc104), _mm512_mullo_epi64(q, vp)),
            );
            let s = _mm512_add_epi64(s, a0);
            let r = reduce_once(reduce_once(reduce_once(s, four_p), two_p), vp);
            ops.store(t, c, r);
        }
    }
    ops.end
}

/// Lemire's exact map (see `sampler`) on 48-bit candidates, p < 2^42:
/// eight candidates — 48 consecutive bytes, spread into lanes by one byte
/// permute — per step, x·p split by `madd52lo`/`madd52hi`, and the kept
/// residues compressed into `out` in order. Reads at most 16 bytes past
/// the `candidates`·6 it maps; stops early when `out` has fewer than eight
/// free slots. Returns (candidates consumed, residues written).
#[target_feature(enable = "avx512f,avx512dq,avx512ifma,avx512bw,avx512vbmi")]
pub(super) fn lemire48_ifma(
    bytes: &[u8],
    candidates: usize,
    p: u64,
    threshold: u64,
    out: &mut [u64],
) -> (usize, usize) {
    // Byte j < 6 of lane i comes from byte 6i + j; bytes 6 and 7 are zeroed.
    let index: [u8; 64] = std::array::from_fn(|b| (6 * (b / 8) + b % 8) as u8);
    // SAFETY: an unaligned 64-byte read of a local array.
    let index = unsafe { _mm512_loadu_si512(index.as_ptr().cast()) };
    let (vp, vt, zero) = (splat(p), splat(threshold), _mm512_setzero_si512());
    let mask48 = splat((1 << 48) - 1);
    let (mut c, mut k) = (0, 0);
    while c + LANES <= candidates && 6 * c + 64 <= bytes.len() && k + LANES <= out.len() {
        // SAFETY: the loop condition keeps the 64 bytes read inside `bytes`.
        let raw = unsafe { _mm512_loadu_si512(bytes.as_ptr().add(6 * c).cast()) };
        let x = _mm512_maskz_permutexvar_epi8(0x3F3F_3F3F_3F3F_3F3F, index, raw);
        // x·p = hi·2^52 + lo: the residue is x·p >> 48, kept if the low 48
        // bits reach the threshold.
        let lo = _mm512_madd52lo_epu64(zero, x, vp);
        let hi = _mm512_madd52hi_epu64(zero, x, vp);
        let r = _mm512_or_si512(_mm512_slli_epi64::<4>(hi), _mm512_srli_epi64::<48>(lo));
        let keep = _mm512_cmpge_epu64_mask(_mm512_and_si512(lo, mask48), vt);
        // SAFETY: k + 8 ≤ out.len() (loop condition); at most 8 lanes written.
        unsafe { _mm512_mask_compressstoreu_epi64(out.as_mut_ptr().add(k).cast(), keep, r) };
        k += keep.count_ones() as usize;
        c += LANES;
    }
    (c, k)
}
