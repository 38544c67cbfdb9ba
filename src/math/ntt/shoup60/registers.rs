//! The three layers of half-size 4, 2, 1 (last in the forward transform,
//! first in the inverse), where a butterfly's partners share a vector: 16
//! elements at a time, regrouped by lane permutations.
//!
//! Each layer is its own pass over the (L1-sized) block. Chaining the three
//! in registers saves the passes' loads and stores but makes each 16
//! elements one long dependency chain (three multiplies of 15-cycle latency
//! in a row) that the out-of-order window cannot cover: those layers then
//! cost 1.7× an ordinary one, against 1.3× as passes. Between passes the
//! data stays in the butterflies' own layout (no permutation back).

use super::{Consts, canonical8, fwd_bf, inv_bf, load, store};
use core::arch::x86_64::*;

/// Index vector from lanes 0..8.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn lanes(l: [i64; 8]) -> __m512i {
    _mm512_setr_epi64(l[0], l[1], l[2], l[3], l[4], l[5], l[6], l[7])
}

/// The forward's last three layers (t = 4, 2, 1), ending canonical. `pos`
/// is n + the block's offset, so the twiddle of the group at element e for
/// half-size t is (pos + e)/(2t).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
pub(super) fn fwd_last3(a: &mut [u64], pos: usize, tw: &[u64], twq: &[u64], c: &Consts) {
    let dup2 = lanes([0, 0, 1, 1, 2, 2, 3, 3]);
    let pair_lo = lanes([0, 1, 8, 9, 4, 5, 12, 13]);
    let pair_hi = lanes([2, 3, 10, 11, 6, 7, 14, 15]);
    let out_lo = lanes([0, 8, 1, 9, 2, 10, 3, 11]);
    let out_hi = lanes([4, 12, 5, 13, 6, 14, 7, 15]);
    let hi32 = |x: __m512i| _mm512_srli_epi64::<32>(x);
    // t = 4: u = [a0..3, b0..3], v = [a4..7, b4..7]; twiddles g, g + 1.
    for e in (0..a.len()).step_by(16) {
        let (va, vb) = (load(a, e), load(a, e + 8));
        let u = _mm512_shuffle_i64x2::<0x44>(va, vb);
        let v = _mm512_shuffle_i64x2::<0xEE>(va, vb);
        let g = (pos + e) / 8;
        let w = _mm512_mask_set1_epi64(_mm512_set1_epi64(tw[g] as i64), 0xF0, tw[g + 1] as i64);
        let wq = _mm512_mask_set1_epi64(_mm512_set1_epi64(twq[g] as i64), 0xF0, twq[g + 1] as i64);
        let (u, v) = fwd_bf(u, v, w, wq, hi32(wq), c);
        store(a, e, u);
        store(a, e + 8, v);
    }
    // t = 2 on that layout: u = [a0,a1,a4,a5,b0,b1,b4,b5], v = partners.
    for e in (0..a.len()).step_by(16) {
        let (x, y) = (load(a, e), load(a, e + 8));
        let (u, v) = (
            _mm512_permutex2var_epi64(x, pair_lo, y),
            _mm512_permutex2var_epi64(x, pair_hi, y),
        );
        let h = (pos + e) / 4;
        let w = _mm512_permutexvar_epi64(dup2, _mm512_castsi256_si512(load4(tw, h)));
        let wq = _mm512_permutexvar_epi64(dup2, _mm512_castsi256_si512(load4(twq, h)));
        let (u, v) = fwd_bf(u, v, w, wq, hi32(wq), c);
        store(a, e, u);
        store(a, e + 8, v);
    }
    // t = 1: u = even elements, v = odd ones; then back to natural order.
    for e in (0..a.len()).step_by(16) {
        let (x, y) = (load(a, e), load(a, e + 8));
        let (u, v) = (_mm512_unpacklo_epi64(x, y), _mm512_unpackhi_epi64(x, y));
        let k = (pos + e) / 2;
        let (w, wq) = (load(tw, k), load(twq, k));
        let (u, v) = fwd_bf(u, v, w, wq, hi32(wq), c);
        let (u, v) = (canonical8(u, c), canonical8(v, c));
        store(a, e, _mm512_permutex2var_epi64(u, out_lo, v));
        store(a, e + 8, _mm512_permutex2var_epi64(u, out_hi, v));
    }
}

/// The inverse's first three layers (t = 1, 2, 4): [`fwd_last3`]'s data
/// movement reversed. Reads `src` when given (an out-of-place transform),
/// else `a`.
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
    let dup2 = lanes([0, 0, 1, 1, 2, 2, 3, 3]);
    let even = lanes([0, 2, 4, 6, 8, 10, 12, 14]);
    let odd = lanes([1, 3, 5, 7, 9, 11, 13, 15]);
    let pair_lo = lanes([0, 1, 8, 9, 4, 5, 12, 13]);
    let pair_hi = lanes([2, 3, 10, 11, 6, 7, 14, 15]);
    let hi32 = |x: __m512i| _mm512_srli_epi64::<32>(x);
    // t = 1: u = even elements, v = odd ones.
    for e in (0..a.len()).step_by(16) {
        let (x, y) = match src {
            Some(s) => (load(s, e), load(s, e + 8)),
            None => (load(a, e), load(a, e + 8)),
        };
        let (u, v) = (
            _mm512_permutex2var_epi64(x, even, y),
            _mm512_permutex2var_epi64(x, odd, y),
        );
        let k = (pos + e) / 2;
        let (w, wq) = (load(tw, k), load(twq, k));
        let (u, v) = inv_bf(u, v, w, wq, hi32(wq), c);
        store(a, e, u);
        store(a, e + 8, v);
    }
    // t = 2 on that layout.
    for e in (0..a.len()).step_by(16) {
        let (x, y) = (load(a, e), load(a, e + 8));
        let (u, v) = (_mm512_unpacklo_epi64(x, y), _mm512_unpackhi_epi64(x, y));
        let h = (pos + e) / 4;
        let w = _mm512_permutexvar_epi64(dup2, _mm512_castsi256_si512(load4(tw, h)));
        let wq = _mm512_permutexvar_epi64(dup2, _mm512_castsi256_si512(load4(twq, h)));
        let (u, v) = inv_bf(u, v, w, wq, hi32(wq), c);
        store(a, e, u);
        store(a, e + 8, v);
    }
    // t = 4, then back to natural order.
    for e in (0..a.len()).step_by(16) {
        let (x, y) = (load(a, e), load(a, e + 8));
        let (u, v) = (
            _mm512_permutex2var_epi64(x, pair_lo, y),
            _mm512_permutex2var_epi64(x, pair_hi, y),
        );
        let g = (pos + e) / 8;
        let w = _mm512_mask_set1_epi64(_mm512_set1_epi64(tw[g] as i64), 0xF0, tw[g + 1] as i64);
        let wq = _mm512_mask_set1_epi64(_mm512_set1_epi64(twq[g] as i64), 0xF0, twq[g + 1] as i64);
        let (u, v) = inv_bf(u, v, w, wq, hi32(wq), c);
        store(a, e, _mm512_shuffle_i64x2::<0x44>(u, v));
        store(a, e + 8, _mm512_shuffle_i64x2::<0xEE>(u, v));
    }
}

/// Four words from i on.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn load4(s: &[u64], i: usize) -> __m256i {
    assert!(i + 4 <= s.len());
    // SAFETY: the assert keeps the 4 words read inside `s`; unaligned load.
    unsafe { _mm256_loadu_si256(s.as_ptr().add(i).cast()) }
}
