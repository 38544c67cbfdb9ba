//! The three layers of half-size 4, 2, 1 (last in the forward transform,
//! first in the inverse), where a butterfly's partners share a vector: 16
//! elements at a time, regrouped by lane permutations.
//!
//! Each layer is a *stage* taking two vectors in the previous stage's layout
//! to two in its own. The stages run either chained in registers (the
//! 52-bit width: its products take 4-cycle multiply-adds) or as three
//! passes over the L1-sized block, storing each stage's layout as it is
//! (the 64-bit width: chaining three products of 15-cycle `vpmullq` in a
//! row makes each 16 elements a dependency chain the out-of-order window
//! cannot cover — those layers then cost 1.7× an ordinary one, against
//! 1.3× as passes).

use super::{Arith, load, store};
use core::arch::x86_64::*;

/// Index vector from lanes 0..8.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn lanes(l: [i64; 8]) -> __m512i {
    _mm512_setr_epi64(l[0], l[1], l[2], l[3], l[4], l[5], l[6], l[7])
}

/// The lane permutations between the natural order and the stages' layouts.
struct Perms {
    dup2: __m512i,
    pair_lo: __m512i,
    pair_hi: __m512i,
    even: __m512i,
    odd: __m512i,
    out_lo: __m512i,
    out_hi: __m512i,
}

impl Perms {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn new() -> Self {
        Perms {
            dup2: lanes([0, 0, 1, 1, 2, 2, 3, 3]),
            pair_lo: lanes([0, 1, 8, 9, 4, 5, 12, 13]),
            pair_hi: lanes([2, 3, 10, 11, 6, 7, 14, 15]),
            even: lanes([0, 2, 4, 6, 8, 10, 12, 14]),
            odd: lanes([1, 3, 5, 7, 9, 11, 13, 15]),
            out_lo: lanes([0, 8, 1, 9, 2, 10, 3, 11]),
            out_hi: lanes([4, 12, 5, 13, 6, 14, 7, 15]),
        }
    }
}

/// Twiddles of half-size t (4, 2 or 1) for the 16 elements from position
/// `at` (n + offset in the transform), in the lanes of that stage's layout:
/// groups g = at/8, g + 1 four lanes each; h = at/4 .. h + 4 two lanes each;
/// k = at/2 .. k + 8.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn twiddles(t: usize, at: usize, tw: &[u64], twq: &[u64], p: &Perms) -> (__m512i, __m512i) {
    match t {
        4 => {
            let g = at / 8;
            let pick = |s: &[u64]| {
                _mm512_mask_set1_epi64(_mm512_set1_epi64(s[g] as i64), 0xF0, s[g + 1] as i64)
            };
            (pick(tw), pick(twq))
        }
        2 => {
            let h = at / 4;
            let pick =
                |s: &[u64]| _mm512_permutexvar_epi64(p.dup2, _mm512_castsi256_si512(load4(s, h)));
            (pick(tw), pick(twq))
        }
        _ => (load(tw, at / 2), load(twq, at / 2)),
    }
}

/// Forward stage S (0, 1, 2: half-size 4, 2, 1) on two vectors: from the
/// natural order (S = 0) or stage S − 1's layout, to stage S's; stage 2
/// returns the natural order, canonical.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn fwd_stage<const S: usize, const N: bool>(
    (x, y): (__m512i, __m512i),
    at: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Arith<N>,
    p: &Perms,
) -> (__m512i, __m512i) {
    let (u, v) = match S {
        // u = [a0..3, b0..3], v = [a4..7, b4..7].
        0 => (
            _mm512_shuffle_i64x2::<0x44>(x, y),
            _mm512_shuffle_i64x2::<0xEE>(x, y),
        ),
        // u = [a0,a1,a4,a5,b0,b1,b4,b5], v = the partners.
        1 => (
            _mm512_permutex2var_epi64(x, p.pair_lo, y),
            _mm512_permutex2var_epi64(x, p.pair_hi, y),
        ),
        // u = even elements, v = odd ones.
        _ => (_mm512_unpacklo_epi64(x, y), _mm512_unpackhi_epi64(x, y)),
    };
    let (w, wq) = twiddles(4 >> S, at, tw, twq, p);
    let (u, v) = c.fwd_bf(u, v, &c.twiddle_vec(w, wq));
    if S < 2 {
        return (u, v);
    }
    let (u, v) = (c.canonical(u), c.canonical(v));
    (
        _mm512_permutex2var_epi64(u, p.out_lo, v),
        _mm512_permutex2var_epi64(u, p.out_hi, v),
    )
}

/// Inverse stage S (0, 1, 2: half-size 1, 2, 4): [`fwd_stage`]'s data
/// movement reversed; stage 2 returns the natural order.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn inv_stage<const S: usize, const N: bool>(
    (x, y): (__m512i, __m512i),
    at: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Arith<N>,
    p: &Perms,
) -> (__m512i, __m512i) {
    let (u, v) = match S {
        0 => (
            _mm512_permutex2var_epi64(x, p.even, y),
            _mm512_permutex2var_epi64(x, p.odd, y),
        ),
        1 => (_mm512_unpacklo_epi64(x, y), _mm512_unpackhi_epi64(x, y)),
        _ => (
            _mm512_permutex2var_epi64(x, p.pair_lo, y),
            _mm512_permutex2var_epi64(x, p.pair_hi, y),
        ),
    };
    let (w, wq) = twiddles(1 << S, at, tw, twq, p);
    let (u, v) = c.inv_bf(u, v, &c.twiddle_vec(w, wq));
    if S < 2 {
        return (u, v);
    }
    (
        _mm512_shuffle_i64x2::<0x44>(u, v),
        _mm512_shuffle_i64x2::<0xEE>(u, v),
    )
}

/// The forward's last three layers over the block `a`, ending canonical.
/// `pos` is n + the block's offset, so the twiddle of the group at element
/// e for half-size t is (pos + e)/(2t).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
pub(super) fn fwd_last3<const N: bool>(
    a: &mut [u64],
    pos: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Arith<N>,
) {
    let p = &Perms::new();
    let at = |e: usize| pos + e;
    if N {
        for e in (0..a.len()).step_by(16) {
            let xy = (load(a, e), load(a, e + 8));
            let xy = fwd_stage::<0, N>(xy, at(e), tw, twq, c, p);
            let xy = fwd_stage::<1, N>(xy, at(e), tw, twq, c, p);
            let (x, y) = fwd_stage::<2, N>(xy, at(e), tw, twq, c, p);
            store(a, e, x);
            store(a, e + 8, y);
        }
    } else {
        macro_rules! pass {
            ($s:literal) => {
                for e in (0..a.len()).step_by(16) {
                    let xy = (load(a, e), load(a, e + 8));
                    let (x, y) = fwd_stage::<$s, N>(xy, at(e), tw, twq, c, p);
                    store(a, e, x);
                    store(a, e + 8, y);
                }
            };
        }
        pass!(0);
        pass!(1);
        pass!(2);
    }
}

/// The inverse's first three layers over the block `a`, reading `src`
/// when given (an out-of-place transform), else `a`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
pub(super) fn inv_first3<const N: bool>(
    a: &mut [u64],
    src: Option<&[u64]>,
    pos: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Arith<N>,
) {
    let p = &Perms::new();
    let at = |e: usize| pos + e;
    let first = |a: &[u64], e: usize| match src {
        Some(s) => (load(s, e), load(s, e + 8)),
        None => (load(a, e), load(a, e + 8)),
    };
    if N {
        for e in (0..a.len()).step_by(16) {
            let xy = inv_stage::<0, N>(first(a, e), at(e), tw, twq, c, p);
            let xy = inv_stage::<1, N>(xy, at(e), tw, twq, c, p);
            let (x, y) = inv_stage::<2, N>(xy, at(e), tw, twq, c, p);
            store(a, e, x);
            store(a, e + 8, y);
        }
    } else {
        macro_rules! pass {
            ($s:literal, $load:expr) => {
                for e in (0..a.len()).step_by(16) {
                    let (x, y) = inv_stage::<$s, N>($load(&*a, e), at(e), tw, twq, c, p);
                    store(a, e, x);
                    store(a, e + 8, y);
                }
            };
        }
        pass!(0, first);
        pass!(1, |a: &[u64], e| (load(a, e), load(a, e + 8)));
        pass!(2, |a: &[u64], e| (load(a, e), load(a, e + 8)));
    }
}

/// Four words from i on.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn load4(s: &[u64], i: usize) -> __m256i {
    assert!(i + 4 <= s.len());
    // SAFETY: the assert keeps the 4 words read inside `s`; unaligned load.
    unsafe { _mm256_loadu_si256(s.as_ptr().add(i).cast()) }
}
