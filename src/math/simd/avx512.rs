//! AVX-512 (F + DQ) versions of the kernels in [`super`], eight
//! coefficients per step. Exact: every lane computes the same integer as the
//! scalar oracle. There is no 64×64-bit high product: Shoup multiplication
//! takes an approximate quotient from three 32×32-bit multiplies
//! (`_mm512_mul_epu32`), the inner products exact 128-bit products from four.
//!
//! The IFMA variants live in [`super::ifma`]. Every function here requires
//! AVX-512 F and DQ; callers check
//! [`super::avx512_available`] first. Each handles the first `n − n % 8`
//! coefficients and returns that count; the caller finishes the tail with
//! the scalar code.

use crate::math::modular::{Modulus, ShoupConst};
use core::arch::x86_64::*;

/// Lanes per vector.
pub(super) const LANES: usize = 8;

#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn load(s: &[u64], i: usize) -> __m512i {
    assert!(i + LANES <= s.len());
    // SAFETY: the assert keeps the 8 lanes read inside `s`; unaligned load.
    unsafe { _mm512_loadu_si512(s.as_ptr().add(i).cast()) }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn store(s: &mut [u64], i: usize, v: __m512i) {
    assert!(i + LANES <= s.len());
    // SAFETY: the assert keeps the 8 lanes written inside `s`; unaligned store.
    unsafe { _mm512_storeu_si512(s.as_mut_ptr().add(i).cast(), v) }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn splat(x: u64) -> __m512i {
    _mm512_set1_epi64(x as i64)
}

/// The 128-bit products a·b as (low, high) words, exactly, from four
/// 32×32-bit multiplies (no 64-bit multiply instruction).
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn mul_wide(a: __m512i, b: __m512i) -> (__m512i, __m512i) {
    let lo32 = _mm512_set1_epi64(0xffff_ffff);
    // Swapping the 32-bit halves (rather than shifting) brings the high
    // halves down for `_mm512_mul_epu32`, which reads only the low halves;
    // it also keeps LLVM from rewriting the whole thing as eight scalar
    // 64×64 multiplies, which it does for the shift form.
    let (a_hi, b_hi) = (
        _mm512_shuffle_epi32::<0b1011_0001>(a),
        _mm512_shuffle_epi32::<0b1011_0001>(b),
    );
    let ll = _mm512_mul_epu32(a, b);
    let lh = _mm512_mul_epu32(a, b_hi);
    let hl = _mm512_mul_epu32(a_hi, b);
    let hh = _mm512_mul_epu32(a_hi, b_hi);
    // The middle column: three terms < 2^32 each, no overflow.
    let mid = _mm512_add_epi64(
        _mm512_srli_epi64::<32>(ll),
        _mm512_add_epi64(_mm512_and_si512(lh, lo32), _mm512_and_si512(hl, lo32)),
    );
    let lo = _mm512_or_si512(_mm512_slli_epi64::<32>(mid), _mm512_and_si512(ll, lo32));
    let hi = _mm512_add_epi64(
        _mm512_add_epi64(hh, _mm512_srli_epi64::<32>(lh)),
        _mm512_add_epi64(_mm512_srli_epi64::<32>(hl), _mm512_srli_epi64::<32>(mid)),
    );
    (lo, hi)
}

/// r − p where that does not wrap, else r (for r < 2p < 2^63).
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn reduce_once(r: __m512i, p: __m512i) -> __m512i {
    _mm512_min_epu64(r, _mm512_sub_epi64(r, p))
}

/// (a + b) mod p for a, b < p.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn add_mod(a: __m512i, b: __m512i, p: __m512i) -> __m512i {
    reduce_once(_mm512_add_epi64(a, b), p)
}

/// (a − b) mod p for a, b < p.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn sub_mod(a: __m512i, b: __m512i, p: __m512i) -> __m512i {
    let d = _mm512_sub_epi64(a, b);
    _mm512_min_epu64(d, _mm512_add_epi64(d, p))
}

/// A Shoup constant broadcast to all lanes, with its modulus.
#[derive(Clone, Copy)]
pub(super) struct VShoup {
    w: __m512i,
    w_shoup: __m512i,
    /// w_shoup with its 32-bit halves swapped.
    w_shoup_hi: __m512i,
    pub(super) p: __m512i,
}

impl VShoup {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn new(m: &Modulus, w: ShoupConst) -> Self {
        let w_shoup = splat(w.w_shoup);
        VShoup {
            w: splat(w.w),
            w_shoup,
            w_shoup_hi: _mm512_shuffle_epi32::<0b1011_0001>(w_shoup),
            p: splat(m.value()),
        }
    }

    /// ⌊x·w'/2^64⌋ − {0, 1, 2}: three of the four 32×32 products, without
    /// the low one and the carries (their sum is below 3, see
    /// `math/ntt/harvey.rs`), so x·w − q̃·p ∈ [0, 4p) (< 2^64 for p < 2^62).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    fn quotient(&self, x: __m512i) -> __m512i {
        let x_hi = _mm512_shuffle_epi32::<0b1011_0001>(x);
        let hh = _mm512_mul_epu32(x_hi, self.w_shoup_hi);
        let hl = _mm512_srli_epi64::<32>(_mm512_mul_epu32(x_hi, self.w_shoup));
        let lh = _mm512_srli_epi64::<32>(_mm512_mul_epu32(x, self.w_shoup_hi));
        _mm512_add_epi64(hh, _mm512_add_epi64(hl, lh))
    }

    /// (x · w) mod p for any x < 2^64 (Shoup with the approximate quotient).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn mul(&self, x: __m512i) -> __m512i {
        let q = self.quotient(x);
        let r = _mm512_sub_epi64(_mm512_mullo_epi64(x, self.w), _mm512_mullo_epi64(q, self.p));
        reduce_once(reduce_once(r, _mm512_slli_epi64::<1>(self.p)), self.p)
    }

    /// x mod p for any x < 2^64, when this constant is 1 (Barrett with the
    /// Shoup quotient; saves the multiplication by w).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn reduce(&self, x: __m512i) -> __m512i {
        let q = self.quotient(x);
        let r = _mm512_sub_epi64(x, _mm512_mullo_epi64(q, self.p));
        reduce_once(reduce_once(r, _mm512_slli_epi64::<1>(self.p)), self.p)
    }
}

/// The kernels that multiply by one constant, written once for both Shoup
/// widths: `mul` is x ↦ x·w mod p (canonical) for the caller's constant w
/// ([`VShoup`] here, the 52-bit one on IFMA). Each returns the
/// coefficients done.
pub(super) struct ByConst<F> {
    pub(super) p: __m512i,
    pub(super) mul: F,
}

impl<F: Fn(__m512i) -> __m512i> ByConst<F> {
    /// x ← x·w.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn mul_assign(&self, x: &mut [u64]) -> usize {
        let end = x.len() - x.len() % LANES;
        for i in (0..end).step_by(LANES) {
            store(x, i, (self.mul)(load(x, i)));
        }
        end
    }

    /// acc ← acc + y·w.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn add_mul_assign(&self, acc: &mut [u64], y: &[u64]) -> usize {
        let len = acc.len().min(y.len());
        let end = len - len % LANES;
        for i in (0..end).step_by(LANES) {
            store(
                acc,
                i,
                add_mod(load(acc, i), (self.mul)(load(y, i)), self.p),
            );
        }
        end
    }

    /// x ← (x ± d)·w.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn combine_assign<const ADD: bool>(&self, x: &mut [u64], d: &[u64]) -> usize {
        let len = x.len().min(d.len());
        let end = len - len % LANES;
        for i in (0..end).step_by(LANES) {
            let (a, b) = (load(x, i), load(d, i));
            let t = if ADD {
                add_mod(a, b, self.p)
            } else {
                sub_mod(a, b, self.p)
            };
            store(x, i, (self.mul)(t));
        }
        end
    }

    /// out ← σ((x − d)·w + c) ([`super::combine_mul_shoup_permuted`]).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq")]
    pub(super) fn combine_permuted(
        &self,
        out: &mut [u64],
        x: &[u64],
        d: &[u64],
        c: Option<&[u64]>,
        blocks: &[(u32, [u8; 8])],
    ) -> usize {
        let mut done = 0;
        for (b, (to, lanes)) in blocks.iter().enumerate().take(out.len() / LANES) {
            let i = b * LANES;
            let y = (self.mul)(sub_mod(load(x, i), load(d, i), self.p));
            let y = match c {
                Some(c) => add_mod(y, load(c, i), self.p),
                None => y,
            };
            store(
                out,
                *to as usize,
                _mm512_permutexvar_epi64(block_lanes(lanes), y),
            );
            done += LANES;
        }
        done
    }
}

/// [`ByConst`] with the 64-bit Shoup product.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
fn by_shoup(m: &Modulus, w: ShoupConst) -> ByConst<impl Fn(__m512i) -> __m512i> {
    let s = VShoup::new(m, w);
    ByConst {
        p: s.p,
        mul: move |x| s.mul(x),
    }
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn mul_shoup_assign(x: &mut [u64], m: &Modulus, w: ShoupConst) -> usize {
    by_shoup(m, w).mul_assign(x)
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn add_mul_shoup_assign(
    acc: &mut [u64],
    y: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    by_shoup(m, w).add_mul_assign(acc, y)
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn combine_mul_shoup_assign<const ADD: bool>(
    x: &mut [u64],
    d: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    by_shoup(m, w).combine_assign::<ADD>(x, d)
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn lift_centered(out: &mut [u64], x: &[u64], q: u64, b: &Modulus) -> usize {
    let one = VShoup::new(b, b.shoup(1));
    let half = splat(q / 2);
    let qb = splat(b.reduce(q));
    let len = out.len().min(x.len());
    let end = len - len % LANES;
    if q <= 2 * b.value() {
        // x < q ≤ 2b: one conditional subtraction reduces x.
        for i in (0..end).step_by(LANES) {
            let xv = load(x, i);
            let big = _mm512_cmpgt_epu64_mask(xv, half);
            let r = sub_mod(
                reduce_once(xv, one.p),
                _mm512_maskz_mov_epi64(big, qb),
                one.p,
            );
            store(out, i, r);
        }
        return end;
    }
    for i in (0..end).step_by(LANES) {
        let xv = load(x, i);
        let big = _mm512_cmpgt_epu64_mask(xv, half);
        let r = sub_mod(one.reduce(xv), _mm512_maskz_mov_epi64(big, qb), one.p);
        store(out, i, r);
    }
    end
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn scale_and_count(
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
    let mut ws = [VShoup::new(&from[0], w[0]); super::MAX_DOT_TERMS];
    for ((s, m), &wi) in ws.iter_mut().zip(from).zip(w) {
        *s = VShoup::new(m, wi);
    }
    for c in (0..end).step_by(LANES) {
        let mut f = _mm512_setzero_pd();
        for (i, (s, &qi)) in ws[..k].iter().zip(inv).enumerate() {
            let yv = s.mul(load(x, i * n + c));
            store(y, i * n + c, yv);
            f = _mm512_add_pd(f, _mm512_mul_pd(_mm512_cvtepu64_pd(yv), _mm512_set1_pd(qi)));
        }
        let r = _mm512_cvt_roundpd_epu64::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(f);
        store(v, c, r);
    }
    end
}

#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn dot_sub(
    out: &mut [u64],
    y: &[u64],
    n: usize,
    w: &[ShoupConst],
    vq: &[u64; 16],
    v: &[u64],
    b: &Modulus,
) -> usize {
    let end = n.min(out.len()) - n.min(out.len()) % LANES;
    let p = splat(b.value());
    let (vq_lo, vq_hi) = (load(vq, 0), load(vq, 8));
    let mut ws = [VShoup::new(b, ShoupConst { w: 0, w_shoup: 0 }); super::MAX_DOT_TERMS];
    let k = w.len().min(super::MAX_DOT_TERMS);
    for (s, &wi) in ws.iter_mut().zip(w) {
        *s = VShoup::new(b, wi);
    }
    for c in (0..end).step_by(LANES) {
        let mut acc = _mm512_setzero_si512();
        for (i, s) in ws[..k].iter().enumerate() {
            acc = add_mod(acc, s.mul(load(y, i * n + c)), p);
        }
        let t = _mm512_permutex2var_epi64(vq_lo, load(v, c), vq_hi);
        store(out, c, sub_mod(acc, t, p));
    }
    end
}

/// The shortest of all slices.
pub(super) fn common_len<const T: usize>(
    out: &[&mut [u64]; T],
    a: &[&[u64]],
    b: &[&[&[u64]]; T],
) -> usize {
    let len = out.iter().map(|o| o.len()).min().unwrap_or(0);
    a.iter()
        .chain(b.iter().flat_map(|bt| bt.iter()))
        .fold(len, |l, s| l.min(s.len()))
}

/// T inner products over `a.len()` ≤ 16 terms, sharing the reads of `a`:
/// out_t[c] = Σ_j a_j[c]·b_t,j[c] mod p all inputs < p < 2^62.
/// Each product is accumulated exactly in 128 bits (lo word with carry into
/// hi), then hi·2^64 + lo is reduced once with two Shoup multiplications.
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn dot_products<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    let len = common_len(&out, a, &b);
    let end = len - len % LANES;
    let two64 = VShoup::new(m, m.shoup(((1u128 << 64) % m.value() as u128) as u64));
    let one = VShoup::new(m, m.shoup(1));
    let one_bit = splat(1);
    let mut out = out;
    for c in (0..end).step_by(LANES) {
        let mut acc = [[_mm512_setzero_si512(); 2]; T];
        for (j, aj) in a.iter().enumerate() {
            let x = load(aj, c);
            for (t, acc_t) in acc.iter_mut().enumerate() {
                let y = load(b[t][j], c);
                let (lo, hi) = mul_wide(x, y);
                acc_t[0] = _mm512_add_epi64(acc_t[0], lo);
                let carry = _mm512_cmplt_epu64_mask(acc_t[0], lo);
                let h = _mm512_add_epi64(acc_t[1], hi);
                acc_t[1] = _mm512_mask_add_epi64(h, carry, h, one_bit);
            }
        }
        for (o, acc_t) in out.iter_mut().zip(acc) {
            store(
                o,
                c,
                add_mod(two64.mul(acc_t[1]), one.reduce(acc_t[0]), one.p),
            );
        }
    }
    end
}

/// [`super::permute_blocks`]: one load, one lane permute and one store per
/// block. Returns the coefficients done (every whole block).
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn permute_blocks(dst: &mut [u64], src: &[u64], blocks: &[(u32, [u8; 8])]) -> usize {
    let mut done = 0;
    for (s, (to, lanes)) in blocks.iter().enumerate().take(src.len() / LANES) {
        let v = _mm512_permutexvar_epi64(block_lanes(lanes), load(src, s * LANES));
        store(dst, *to as usize, v);
        done += LANES;
    }
    done
}

/// The lane indices of one automorphism block, as a permute vector.
#[inline]
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn block_lanes(lanes: &[u8; 8]) -> __m512i {
    _mm512_cvtepu8_epi64(_mm_set_epi64x(0, i64::from_le_bytes(*lanes)))
}

/// [`super::combine_mul_shoup_permuted`]; returns the coefficients done.
#[allow(clippy::too_many_arguments)] // mirrors the dispatcher
#[target_feature(enable = "avx512f,avx512dq")]
pub(super) fn combine_mul_shoup_permuted(
    out: &mut [u64],
    x: &[u64],
    d: &[u64],
    c: Option<&[u64]>,
    m: &Modulus,
    w: ShoupConst,
    blocks: &[(u32, [u8; 8])],
) -> usize {
    by_shoup(m, w).combine_permuted(out, x, d, c, blocks)
}
