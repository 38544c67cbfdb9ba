//! The three layers of half-size 4, 2, 1 (last in the forward transform,
//! first in the inverse), done in registers on 16 elements at a time with
//! lane permutations, so they cost no extra memory passes.

use super::{Consts, canonical8, fwd_bf, inv_bf, load, store, swap_halves};
use core::arch::x86_64::*;

/// Twiddles `tw[g + idx[l]]` per lane (a small gather by permutation).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn twiddles(tw: &[u64], twq: &[u64], g: usize, idx: __m512i) -> (__m512i, __m512i, __m512i) {
    let w = _mm512_permutexvar_epi64(idx, load(tw, g));
    let wq = _mm512_permutexvar_epi64(idx, load(twq, g));
    (w, wq, swap_halves(wq))
}

/// Index vector from lanes 0..8.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn lanes(l: [i64; 8]) -> __m512i {
    _mm512_setr_epi64(l[0], l[1], l[2], l[3], l[4], l[5], l[6], l[7])
}

/// The forward's last three layers (t = 4, 2, 1) in registers, 16 elements
/// at a time, ending canonical. `pos` is n + the block's offset, so the
/// twiddle of the group at element e for half-size t is (pos + e)/(2t).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
pub(super) fn fwd_last3(a: &mut [u64], pos: usize, tw: &[u64], twq: &[u64], c: &Consts) {
    // Twiddle tables have n entries; the largest read, tw[(pos + e)/2 .. + 8],
    // ends at (2n − 16)/2 + 8 = n.
    let rep4 = lanes([0, 0, 0, 0, 1, 1, 1, 1]);
    let rep2 = lanes([0, 0, 1, 1, 2, 2, 3, 3]);
    let id = lanes([0, 1, 2, 3, 4, 5, 6, 7]);
    let pair_lo = lanes([0, 1, 8, 9, 4, 5, 12, 13]);
    let pair_hi = lanes([2, 3, 10, 11, 6, 7, 14, 15]);
    let out_lo = lanes([0, 8, 1, 9, 2, 10, 3, 11]);
    let out_hi = lanes([4, 12, 5, 13, 6, 14, 7, 15]);
    for e in (0..a.len()).step_by(16) {
        let (va, vb) = (load(a, e), load(a, e + 8));
        // t = 4: u = [a0..3, b0..3], v = [a4..7, b4..7].
        let u = _mm512_shuffle_i64x2::<0x44>(va, vb);
        let v = _mm512_shuffle_i64x2::<0xEE>(va, vb);
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 8, rep4);
        let (u, v) = fwd_bf(u, v, w, wq, wqh, c);
        // t = 2: u = [a0,a1,a4,a5,b0,b1,b4,b5], v = the partners.
        let (u, v) = (
            _mm512_permutex2var_epi64(u, pair_lo, v),
            _mm512_permutex2var_epi64(u, pair_hi, v),
        );
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 4, rep2);
        let (u, v) = fwd_bf(u, v, w, wq, wqh, c);
        // t = 1: u = even elements, v = odd ones.
        let (u, v) = (_mm512_unpacklo_epi64(u, v), _mm512_unpackhi_epi64(u, v));
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 2, id);
        let (u, v) = fwd_bf(u, v, w, wq, wqh, c);
        let (u, v) = (canonical8(u, c), canonical8(v, c));
        store(a, e, _mm512_permutex2var_epi64(u, out_lo, v));
        store(a, e + 8, _mm512_permutex2var_epi64(u, out_hi, v));
    }
}

/// The inverse's first three layers (t = 1, 2, 4) in registers; the exact
/// reverse of [`fwd_last3`]'s data movement. Reads `src` when given (an
/// out-of-place transform), else `a`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
pub(super) fn inv_first3(
    a: &mut [u64],
    src: Option<&[u64]>,
    pos: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Consts,
) {
    let rep4 = lanes([0, 0, 0, 0, 1, 1, 1, 1]);
    let rep2 = lanes([0, 0, 1, 1, 2, 2, 3, 3]);
    let id = lanes([0, 1, 2, 3, 4, 5, 6, 7]);
    let even = lanes([0, 2, 4, 6, 8, 10, 12, 14]);
    let odd = lanes([1, 3, 5, 7, 9, 11, 13, 15]);
    let pair_lo = lanes([0, 1, 8, 9, 4, 5, 12, 13]);
    let pair_hi = lanes([2, 3, 10, 11, 6, 7, 14, 15]);
    for e in (0..a.len()).step_by(16) {
        let (va, vb) = match src {
            Some(s) => (load(s, e), load(s, e + 8)),
            None => (load(a, e), load(a, e + 8)),
        };
        let (u, v) = (
            _mm512_permutex2var_epi64(va, even, vb),
            _mm512_permutex2var_epi64(va, odd, vb),
        );
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 2, id);
        let (u, v) = inv_bf(u, v, w, wq, wqh, c);
        let (u, v) = (_mm512_unpacklo_epi64(u, v), _mm512_unpackhi_epi64(u, v));
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 4, rep2);
        let (u, v) = inv_bf(u, v, w, wq, wqh, c);
        let (u, v) = (
            _mm512_permutex2var_epi64(u, pair_lo, v),
            _mm512_permutex2var_epi64(u, pair_hi, v),
        );
        let (w, wq, wqh) = twiddles(tw, twq, (pos + e) / 8, rep4);
        let (u, v) = inv_bf(u, v, w, wq, wqh, c);
        store(a, e, _mm512_shuffle_i64x2::<0x44>(u, v));
        store(a, e + 8, _mm512_shuffle_i64x2::<0xEE>(u, v));
    }
}
