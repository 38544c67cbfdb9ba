//! AVX2 versions of kernels in [`super`], four coefficients per step, for
//! the SIMD class `avx2`. Exact: every lane computes the same integer as
//! the scalar oracle. AVX2 has neither a 64×64-bit multiply nor a u64 ↔ f64
//! conversion, so products come from 32×32-bit multiplies
//! (`_mm256_mul_epu32`) and the reduction's quotient from an f64 estimate
//! (integers below 2^52 convert exactly through the 2^52 exponent trick).
//!
//! Every function here requires AVX2 and FMA; callers check
//! [`super::avx2_available`] first. Each handles the first `n − n % 4`
//! coefficients and returns that count; the caller finishes the tail with
//! the scalar code.

use crate::math::modular::{Modulus, ShoupConst};
use core::arch::x86_64::*;

/// Lanes per vector.
const LANES: usize = 4;

/// Below this bound (and for at most [`super::DOT_PRODUCT_CHUNK`] terms) a
/// modulus takes [`dot_products`]: every partial sum stays below 2^52.
pub(super) const DOT_MODULUS: u64 = 1 << 45;

#[inline]
#[target_feature(enable = "avx2,fma")]
fn load(s: &[u64], i: usize) -> __m256i {
    assert!(i + LANES <= s.len());
    // SAFETY: the assert keeps the 4 lanes read inside `s`; unaligned load.
    unsafe { _mm256_loadu_si256(s.as_ptr().add(i).cast()) }
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn store(s: &mut [u64], i: usize, v: __m256i) {
    assert!(i + LANES <= s.len());
    // SAFETY: the assert keeps the 4 lanes written inside `s`; unaligned store.
    unsafe { _mm256_storeu_si256(s.as_mut_ptr().add(i).cast(), v) }
}

/// x in every 64-bit lane.
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn splat(x: u64) -> __m256i {
    _mm256_set1_epi64x(x as i64)
}

/// 2^52 as f64, and its bit pattern: x < 2^52 ORed into the pattern's
/// mantissa is the double 2^52 + x.
const MAGIC: f64 = 4_503_599_627_370_496.0;

/// x < 2^52 as f64, exactly.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn to_f64(x: __m256i) -> __m256d {
    let magic = _mm256_set1_pd(MAGIC);
    _mm256_sub_pd(
        _mm256_castsi256_pd(_mm256_or_si256(x, _mm256_castpd_si256(magic))),
        magic,
    )
}

/// The integer nearest to x, for −0.5 < x < 2^52 − 1 (adding 2^52 rounds
/// to an integer, which then sits in the mantissa).
#[inline]
#[target_feature(enable = "avx2,fma")]
fn round_to_u64(x: __m256d) -> __m256i {
    let magic = _mm256_set1_pd(MAGIC);
    _mm256_sub_epi64(
        _mm256_castpd_si256(_mm256_add_pd(x, magic)),
        _mm256_castpd_si256(magic),
    )
}

/// T inner products over k ≤ 8 terms sharing the reads of `a`:
/// out_t[c] = Σ_j a_j[c]·b_t,j[c] mod p, all inputs < p < 2^45.
///
/// With x = x_h·2^32 + x_l (x_h < 2^13), each product is split into its
/// four 32×32-bit partial products and the columns are summed apart: the
/// low words of x_l·y_l (sum L < 2^35), their high words plus the cross
/// terms (M < 2^50) and x_h·y_h (H < 2^29), so S = H·2^64 + M·2^32 + L
/// exactly. S < k·p², so q = S/p < 2^48; its f64 estimate from the three
/// columns is within 2^-3 of it (four roundings of relative 2^-53), and
/// rounded it is ⌊S/p⌋ or one off either way. r = S − q̃·p ∈ [−p, 2p) is
/// then exact in wrapping 64-bit arithmetic and one correction each way
/// makes it canonical.
#[target_feature(enable = "avx2,fma")]
pub(super) fn dot_products<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) -> usize {
    let len = out.iter().map(|o| o.len()).min().unwrap_or(0);
    let len = a
        .iter()
        .chain(b.iter().flat_map(|bt| bt.iter()))
        .fold(len, |l, s| l.min(s.len()));
    let end = len - len % LANES;
    let p = m.value();
    let (pv, p_hi, p_minus_1) = (splat(p), splat(p >> 32), splat(p - 1));
    let p_inv = _mm256_set1_pd(1.0 / p as f64);
    let (low32, two32, two64) = (
        splat(0xffff_ffff),
        _mm256_set1_pd(4_294_967_296.0),
        _mm256_set1_pd(18_446_744_073_709_551_616.0),
    );
    let zero = _mm256_setzero_si256();
    let mut out = out;
    for c in (0..end).step_by(LANES) {
        // Per output: [L, M, H].
        let mut acc = [[zero; 3]; T];
        for (j, aj) in a.iter().enumerate() {
            let x = load(aj, c);
            let x_h = _mm256_srli_epi64::<32>(x);
            for (t, [lo, mid, hi]) in acc.iter_mut().enumerate() {
                let y = load(b[t][j], c);
                let y_h = _mm256_srli_epi64::<32>(y);
                let ll = _mm256_mul_epu32(x, y);
                *lo = _mm256_add_epi64(*lo, _mm256_and_si256(ll, low32));
                let cross = _mm256_add_epi64(_mm256_mul_epu32(x, y_h), _mm256_mul_epu32(x_h, y));
                *mid = _mm256_add_epi64(*mid, _mm256_add_epi64(cross, _mm256_srli_epi64::<32>(ll)));
                *hi = _mm256_add_epi64(*hi, _mm256_mul_epu32(x_h, y_h));
            }
        }
        for (o, [lo, mid, hi]) in out.iter_mut().zip(acc) {
            let s = _mm256_fmadd_pd(
                to_f64(hi),
                two64,
                _mm256_fmadd_pd(to_f64(mid), two32, to_f64(lo)),
            );
            let q = round_to_u64(_mm256_mul_pd(s, p_inv));
            // q·p mod 2^64 (q < 2^48, so q_h·p_h·2^64 vanishes).
            let q_h = _mm256_srli_epi64::<32>(q);
            let qp_cross = _mm256_add_epi64(_mm256_mul_epu32(q_h, pv), _mm256_mul_epu32(q, p_hi));
            let qp = _mm256_add_epi64(_mm256_mul_epu32(q, pv), _mm256_slli_epi64::<32>(qp_cross));
            let s_low = _mm256_add_epi64(lo, _mm256_slli_epi64::<32>(mid));
            let r = _mm256_sub_epi64(s_low, qp);
            // r ∈ [−p, 2p): add p if negative, subtract it if ≥ p.
            let r = _mm256_add_epi64(r, _mm256_and_si256(_mm256_cmpgt_epi64(zero, r), pv));
            let r = _mm256_sub_epi64(r, _mm256_and_si256(_mm256_cmpgt_epi64(r, p_minus_1), pv));
            store(o, c, r);
        }
    }
    end
}

/// Below this bound a modulus takes the Shoup kernels here: their lazy
/// values (< 4p) stay below 2^63, where AVX2's signed compares are right.
pub(super) const SHOUP_MODULUS: u64 = 1 << 61;

/// x − m where x ≥ m, else x (x, m < 2^63).
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(crate) fn cond_sub(x: __m256i, m: __m256i) -> __m256i {
    let ge = _mm256_cmpgt_epi64(x, _mm256_sub_epi64(m, splat(1)));
    _mm256_sub_epi64(x, _mm256_and_si256(ge, m))
}

/// x·y − u·v mod 2^64 from six 32×32-bit multiplies (`_h`: the high
/// halves), the cross terms of both products shifted once: a Shoup
/// product's remainder.
#[inline]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)] // four operands and their halves
pub(crate) fn mul_sub_lo(
    x: __m256i,
    x_h: __m256i,
    y: __m256i,
    y_h: __m256i,
    u: __m256i,
    u_h: __m256i,
    v: __m256i,
    v_h: __m256i,
) -> __m256i {
    let cross = _mm256_sub_epi64(
        _mm256_add_epi64(_mm256_mul_epu32(x_h, y), _mm256_mul_epu32(x, y_h)),
        _mm256_add_epi64(_mm256_mul_epu32(u_h, v), _mm256_mul_epu32(u, v_h)),
    );
    let low = _mm256_sub_epi64(_mm256_mul_epu32(x, y), _mm256_mul_epu32(u, v));
    _mm256_add_epi64(low, _mm256_slli_epi64::<32>(cross))
}

/// A Shoup constant (w, w' = ⌊w·2^64/p⌋) and p < [`SHOUP_MODULUS`] in
/// every lane, with their high halves.
#[derive(Clone, Copy)]
struct VShoup {
    w: __m256i,
    w_h: __m256i,
    ws: __m256i,
    ws_h: __m256i,
    p: __m256i,
    p_h: __m256i,
    two_p: __m256i,
}

impl VShoup {
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn new(m: &Modulus, c: ShoupConst) -> Self {
        let p = m.value();
        VShoup {
            w: splat(c.w),
            w_h: splat(c.w >> 32),
            ws: splat(c.w_shoup),
            ws_h: splat(c.w_shoup >> 32),
            p: splat(p),
            p_h: splat(p >> 32),
            two_p: splat(2 * p),
        }
    }

    /// y·w mod p in [0, 2p), for any y < 2^64. The quotient estimate
    /// q̃ = y_h·w'_h + ⌊y_h·w'_l/2^32⌋ + ⌊y_l·w'_h/2^32⌋ drops two
    /// fractional parts and y_l·w'_l/2^64, so it is at most two below
    /// Shoup's ⌊y·w'/2^64⌋, itself at most one below ⌊y·w/p⌋:
    /// y·w − q̃·p ∈ [0, 4p), exact in wrapping 64-bit arithmetic as 4p <
    /// 2^63; one conditional subtraction of 2p follows.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn mul_lazy(&self, y: __m256i) -> __m256i {
        let y_h = _mm256_srli_epi64::<32>(y);
        let q = _mm256_add_epi64(
            _mm256_mul_epu32(y_h, self.ws_h),
            _mm256_add_epi64(
                _mm256_srli_epi64::<32>(_mm256_mul_epu32(y_h, self.ws)),
                _mm256_srli_epi64::<32>(_mm256_mul_epu32(y, self.ws_h)),
            ),
        );
        let q_h = _mm256_srli_epi64::<32>(q);
        let t = mul_sub_lo(y, y_h, self.w, self.w_h, q, q_h, self.p, self.p_h);
        cond_sub(t, self.two_p)
    }

    /// y·w mod p, canonical.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn mul(&self, y: __m256i) -> __m256i {
        cond_sub(self.mul_lazy(y), self.p)
    }
}

/// [`super::scale_and_count`] for source moduli below [`SHOUP_MODULUS`]:
/// y_i = x_i·w_i mod q_i, and v = round_ties_even(Σ_i f64(y_i)·inv_i) in
/// the oracle's order of f64 operations (f64(y) rounds y = y_h·2^32 + y_l
/// once, as one fused multiply-add of exact halves).
#[target_feature(enable = "avx2,fma")]
pub(super) fn scale_and_count(
    x: &[u64],
    n: usize,
    from: &[Modulus],
    w: &[ShoupConst],
    inv: &[f64],
    y: &mut [u64],
    v: &mut [u64],
) -> usize {
    let end = n.min(v.len()) - n.min(v.len()) % LANES;
    let k = from
        .len()
        .min(w.len())
        .min(inv.len())
        .min(super::MAX_DOT_TERMS);
    let zero = VShoup::new(&from[0], ShoupConst { w: 0, w_shoup: 0 });
    let mut ws = [zero; super::MAX_DOT_TERMS];
    for ((s, m), &wi) in ws.iter_mut().zip(from).zip(w) {
        *s = VShoup::new(m, wi);
    }
    let (low32, two32) = (splat(0xffff_ffff), _mm256_set1_pd(4_294_967_296.0));
    for c in (0..end).step_by(LANES) {
        let mut f = _mm256_setzero_pd();
        for (i, s) in ws[..k].iter().enumerate() {
            let yc = s.mul(load(x, i * n + c));
            store(y, i * n + c, yc);
            let yf = _mm256_fmadd_pd(
                to_f64(_mm256_srli_epi64::<32>(yc)),
                two32,
                to_f64(_mm256_and_si256(yc, low32)),
            );
            f = _mm256_add_pd(f, _mm256_mul_pd(yf, _mm256_set1_pd(inv[i])));
        }
        let r = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(f);
        store(v, c, round_to_u64(r));
    }
    end
}

/// [`super::dot_sub`] for a target modulus below [`SHOUP_MODULUS`]: the
/// sum kept in [0, 2p) term by term, made canonical once, then the
/// table entry for v subtracted.
#[allow(clippy::too_many_arguments)] // mirrors the oracle
#[target_feature(enable = "avx2,fma")]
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
    let k = w.len().min(super::MAX_DOT_TERMS);
    let mut ws = [VShoup::new(b, ShoupConst { w: 0, w_shoup: 0 }); super::MAX_DOT_TERMS];
    for (s, &wi) in ws.iter_mut().zip(w) {
        *s = VShoup::new(b, wi);
    }
    let (p, two_p, zero, fifteen) = (
        splat(b.value()),
        splat(2 * b.value()),
        _mm256_setzero_si256(),
        splat(15),
    );
    for c in (0..end).step_by(LANES) {
        let mut acc = zero;
        for (i, s) in ws[..k].iter().enumerate() {
            acc = cond_sub(_mm256_add_epi64(acc, s.mul_lazy(load(y, i * n + c))), two_p);
        }
        let acc = cond_sub(acc, p);
        let idx = _mm256_and_si256(load(v, c), fifteen);
        // SAFETY: every index is below 16, the table's length.
        let t = unsafe { _mm256_i64gather_epi64::<8>(vq.as_ptr().cast(), idx) };
        let r = _mm256_sub_epi64(acc, t);
        store(
            out,
            c,
            _mm256_add_epi64(r, _mm256_and_si256(_mm256_cmpgt_epi64(zero, r), p)),
        );
    }
    end
}

/// a + b mod p for a, b < p < 2^62.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn add_mod(a: __m256i, b: __m256i, p: __m256i) -> __m256i {
    cond_sub(_mm256_add_epi64(a, b), p)
}

/// a − b mod p for a, b < p < 2^62.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn sub_mod(a: __m256i, b: __m256i, p: __m256i) -> __m256i {
    let r = _mm256_sub_epi64(a, b);
    let neg = _mm256_cmpgt_epi64(_mm256_setzero_si256(), r);
    _mm256_add_epi64(r, _mm256_and_si256(neg, p))
}

/// [`super::mul_shoup_assign`] for p < [`SHOUP_MODULUS`].
#[target_feature(enable = "avx2,fma")]
pub(super) fn mul_shoup_assign(x: &mut [u64], m: &Modulus, w: ShoupConst) -> usize {
    let s = VShoup::new(m, w);
    let end = x.len() - x.len() % LANES;
    for i in (0..end).step_by(LANES) {
        store(x, i, s.mul(load(x, i)));
    }
    end
}

/// [`super::add_mul_shoup_assign`] for p < [`SHOUP_MODULUS`].
#[target_feature(enable = "avx2,fma")]
pub(super) fn add_mul_shoup_assign(
    acc: &mut [u64],
    y: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    let s = VShoup::new(m, w);
    let len = acc.len().min(y.len());
    let end = len - len % LANES;
    for i in (0..end).step_by(LANES) {
        store(acc, i, add_mod(load(acc, i), s.mul(load(y, i)), s.p));
    }
    end
}

/// [`super::combine_mul_shoup_assign`] for p < [`SHOUP_MODULUS`].
#[target_feature(enable = "avx2,fma")]
pub(super) fn combine_mul_shoup_assign<const ADD: bool>(
    x: &mut [u64],
    d: &[u64],
    m: &Modulus,
    w: ShoupConst,
) -> usize {
    let s = VShoup::new(m, w);
    let len = x.len().min(d.len());
    let end = len - len % LANES;
    for i in (0..end).step_by(LANES) {
        let (a, b) = (load(x, i), load(d, i));
        let t = if ADD {
            add_mod(a, b, s.p)
        } else {
            sub_mod(a, b, s.p)
        };
        store(x, i, s.mul(t));
    }
    end
}

/// [`super::combine_mul_shoup_permuted`] for p < [`SHOUP_MODULUS`]: each
/// block of eight computed in two vectors, then moved to its permuted
/// place. Returns the coefficients done (every whole block in range).
#[target_feature(enable = "avx2,fma")]
pub(super) fn combine_mul_shoup_permuted(
    out: &mut [u64],
    x: &[u64],
    d: &[u64],
    c: Option<&[u64]>,
    m: &Modulus,
    w: ShoupConst,
    blocks: &[(u32, [u8; 8])],
) -> usize {
    let s = VShoup::new(m, w);
    let len = x.len().min(d.len()).min(c.map_or(usize::MAX, <[u64]>::len));
    let mut done = 0;
    let mut y = [0u64; 8];
    for (b, (to, lanes)) in blocks.iter().enumerate().take(len / 8) {
        let to = *to as usize;
        if to + 8 > out.len() {
            break;
        }
        for half in [0, LANES] {
            let i = 8 * b + half;
            let v = s.mul(sub_mod(load(x, i), load(d, i), s.p));
            let v = match c {
                Some(c) => add_mod(v, load(c, i), s.p),
                None => v,
            };
            store(&mut y, half, v);
        }
        for (o, &l) in out[to..to + 8].iter_mut().zip(lanes) {
            *o = y[l as usize & 7];
        }
        done += 8;
    }
    done
}

/// [`super::lift_centered`] for b < [`SHOUP_MODULUS`] and x < q < 2^63:
/// x mod b (one conditional subtraction when q ≤ 2b, else a Shoup product
/// with 1), minus q mod b where x > q/2.
#[target_feature(enable = "avx2,fma")]
pub(super) fn lift_centered(out: &mut [u64], x: &[u64], q: u64, b: &Modulus) -> usize {
    let one = VShoup::new(b, b.shoup(1));
    let (half, qb) = (splat(q / 2), splat(b.reduce(q)));
    let len = out.len().min(x.len());
    let end = len - len % LANES;
    if q <= 2 * b.value() {
        // x < q ≤ 2b: one conditional subtraction reduces x.
        for i in (0..end).step_by(LANES) {
            let xv = load(x, i);
            let big = _mm256_cmpgt_epi64(xv, half);
            let r = sub_mod(cond_sub(xv, one.p), _mm256_and_si256(big, qb), one.p);
            store(out, i, r);
        }
        return end;
    }
    for i in (0..end).step_by(LANES) {
        let xv = load(x, i);
        let big = _mm256_cmpgt_epi64(xv, half);
        let r = sub_mod(one.mul(xv), _mm256_and_si256(big, qb), one.p);
        store(out, i, r);
    }
    end
}
