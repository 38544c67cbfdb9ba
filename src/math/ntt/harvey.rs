//! An AVX-512 negacyclic NTT with Harvey's lazy butterflies and Shoup twiddle
//! products, in two widths that share every layer and schedule:
//!
//! * **64-bit** ([`Arith<false>`], 2^50 ≤ p < 2^61): w' = ⌊w·2^64/p⌋ and an
//!   *approximate* quotient q̃ = y_h·w'_h + ⌊y_h·w'_l/2^32⌋ + ⌊y_l·w'_h/2^32⌋
//!   (32-bit halves), three `_mm512_mul_epu32` and no carries. The dropped
//!   terms (two fractional parts and y_l·w'_l/2^64) sum to < 3, so
//!   q − q̃ ∈ {0, 1, 2} and t̃ = y·w − q̃·p ∈ [0, 4p) for every y < 2^64; as
//!   4p < 2^63, t̃ computed with wrapping 64-bit products
//!   (`_mm512_mullo_epi64`) is exact. Lazy bound B = 4.
//! * **52-bit** ([`Arith<true>`], p < 2^50, AVX-512 IFMA): w' = ⌊w·2^52/p⌋,
//!   q = ⌊y·w'/2^52⌋ from one `madd52hi` is at most one short for y < 2^52,
//!   so t = y·w − q·p ∈ [0, 2p) is exact modulo 2^52 (two `madd52lo`).
//!   Lazy bound B = 2.
//!
//! Lazy ranges (B·p products; 2B·p < 2^52 or 2^64, so nothing wraps):
//! * forward (Cooley–Tukey): every value stays in [0, 2B·p). A butterfly
//!   takes z0, z1 < 2B·p, reduces z0 once to [0, B·p), t = z1·w ∈ [0, B·p),
//!   and outputs z0 + t and z0 − t + B·p, both below 2B·p. The last layer
//!   reduces to [0, p).
//! * inverse (Gentleman–Sande): every value stays in [0, B·p). z0 + z1 is
//!   reduced once to [0, B·p); (z0 − z1 + B·p) < 2B·p times w is in
//!   [0, B·p). The last layer also multiplies by n⁻¹ (folded into its
//!   twiddles) and reduces to [0, p).
//!
//! Outputs are canonical, so with the same ψ and order they equal
//! tfhe-ntt's bit for bit. Schedule (forward; the inverse mirrors it): the
//! layers wider than an L1 block (16 KiB) run as outer passes over the
//! whole polynomial, up to three layers per pass (radix 8: each eight
//! vectors go through all three in registers, one trip through L2 instead
//! of three); the first pass can read a single-prime source and lift it on
//! the fly ([`Harvey::fwd_lifted`]). Then each block runs its remaining
//! layers while it stays in L1; the last three, whose partners share a
//! vector, regroup lanes by permutation ([`registers`]).

mod registers;

use crate::math::modular::Modulus;
use crate::math::simd::FoldedLift;
use core::arch::x86_64::*;
use registers::{fwd_last3, inv_first3};

/// Elements per cache block (16 KiB) for the inner layers.
const BLOCK: usize = 2048;

/// Most layers one outer pass chains for the 64-bit width (the 52-bit one
/// takes three): chaining three of its 15-cycle-latency products in a row
/// makes the pass latency-bound.
const WIDE_K: u32 = 2;

/// Below this bound a prime takes the 52-bit (IFMA) products.
const NARROW_MODULUS: u64 = 1 << 50;

/// Twiddles ψ^(±bitrev(k)) with their Shoup constants (for the width p
/// takes), per transform direction.
pub(super) struct Harvey {
    n: usize,
    p: u64,
    narrow: bool,
    fwd_w: Vec<u64>,
    fwd_wq: Vec<u64>,
    /// Entry 1 (the last layer's twiddle) includes the factor n⁻¹.
    inv_w: Vec<u64>,
    inv_wq: Vec<u64>,
    n_inv: u64,
    n_inv_q: u64,
}

/// AVX-512 F + DQ + IFMA in force (the crate's checks) plus BW (byte
/// shuffles).
pub(super) fn kernel_available() -> bool {
    super::super::simd::ifma_available() && std::is_x86_feature_detected!("avx512bw")
}

/// Calls the kernel `$f` for the plan's width.
macro_rules! by_width {
    ($plan:expr, $f:ident($($arg:expr),*)) => {
        // SAFETY: `Harvey::new` checked the CPU features at run time.
        unsafe {
            if $plan.narrow {
                $plan.$f::<true>($($arg),*)
            } else {
                $plan.$f::<false>($($arg),*)
            }
        }
    };
}

impl Harvey {
    /// Tables for size n ≥ 16 modulo p < 2^61 with primitive 2n-th root ψ;
    /// `None` when the kernel cannot run (size, modulus, or CPU).
    pub(super) fn new(n: usize, m: &Modulus, psi: u64) -> Option<Self> {
        let p = m.value();
        if n < 16 || !n.is_power_of_two() || p >= 1 << 61 || !kernel_available() {
            return None;
        }
        let narrow = p < NARROW_MODULUS;
        let (fwd_w, inv_w, n_inv) = super::bitrev_twiddles(n, m, psi)?;
        let shoup = |w: u64| (((w as u128) << if narrow { 52 } else { 64 }) / p as u128) as u64;
        Some(Harvey {
            n,
            p,
            narrow,
            fwd_wq: fwd_w.iter().map(|&w| shoup(w)).collect(),
            inv_wq: inv_w.iter().map(|&w| shoup(w)).collect(),
            fwd_w,
            inv_w,
            n_inv,
            n_inv_q: shoup(n_inv),
        })
    }

    /// Coefficients (< p) → evaluations in bit-reversed order, canonical.
    pub(super) fn fwd(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        by_width!(self, fwd_avx512(a, None))
    }

    /// How the first pass brings residues modulo q to p, if it can: q/2 < p
    /// (a conditional addition), or, for the 52-bit width, a [`FoldedLift`].
    fn lift_from(&self, q: u64) -> Option<Lift> {
        if q / 2 < self.p {
            Some(Lift::Add { q })
        } else if self.narrow {
            FoldedLift::new(q, self.p).map(Lift::Fold)
        } else {
            None
        }
    }

    /// Whether [`Harvey::fwd_lifted`] takes residues modulo q.
    pub(super) fn lifts(&self, q: u64) -> bool {
        self.lift_from(q).is_some()
    }

    /// out ← fwd(lift(x)) for residues x < q ([`Harvey::lifts`]), where
    /// lift is the centered residue brought to p: the lift runs inside the
    /// first pass instead of as its own.
    pub(super) fn fwd_lifted(&self, out: &mut [u64], x: &[u64], q: u64) {
        let lift = self.lift_from(q).expect("fwd_lifted needs `lifts(q)`");
        assert!(out.len() == self.n && x.len() == self.n);
        by_width!(self, fwd_avx512(out, Some((x, lift))))
    }

    /// Evaluations (< p, bit-reversed) → coefficients divided by n, canonical.
    pub(super) fn inv(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        by_width!(self, inv_avx512(a, None))
    }

    /// out ← inv(src), reading src only in the first pass.
    pub(super) fn inv_into(&self, out: &mut [u64], src: &[u64]) {
        assert!(out.len() == self.n && src.len() == self.n);
        by_width!(self, inv_avx512(out, Some(src)))
    }

    /// The layers too wide for a cache block, as (half-size of the pass's
    /// widest layer, layers in the pass), widest first, three per pass
    /// ([`WIDE_K`] for the 64-bit width). At least the first layer, so a
    /// lifted input always has a pass to ride on.
    fn outer_passes(&self) -> impl DoubleEndedIterator<Item = (usize, u32)> {
        let (n, narrow) = (self.n, self.narrow);
        let most = if narrow { 3 } else { WIDE_K };
        let mut passes = [(0, 0); usize::BITS as usize];
        let wide_layers = n.trailing_zeros().saturating_sub(BLOCK.trailing_zeros());
        let (mut t, mut left, mut count) = (n / 2, wide_layers.max(1), 0);
        while left > 0 {
            let k = left.min(most);
            passes[count] = (t, k);
            (t, left, count) = (t >> k, left - k, count + 1);
        }
        passes.into_iter().take(count)
    }

    /// The forward transform of `a`, or of lift(x) into `a` when `lifted`
    /// is (x, how).
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn fwd_avx512<const N: bool>(&self, a: &mut [u64], mut lifted: Option<(&[u64], Lift)>) {
        let (n, c) = (self.n, &Arith::<N>::new(self.p));
        let mut t = n / 2;
        for (top, k) in self.outer_passes() {
            self.outer_pass::<true, N>(a, top, k, lifted.take(), c);
            t = top >> k;
        }
        let blk = BLOCK.min(n);
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let mut t = t;
            while t >= 8 {
                layer::<true, N>(block, t, (n + off) / (2 * t), &self.fwd_w, &self.fwd_wq, c);
                t /= 2;
            }
            fwd_last3(block, n + off, &self.fwd_w, &self.fwd_wq, c);
        }
    }

    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn inv_avx512<const N: bool>(&self, a: &mut [u64], src: Option<&[u64]>) {
        let (n, c) = (self.n, &Arith::<N>::new(self.p));
        let blk = BLOCK.min(n);
        let lowest = self
            .outer_passes()
            .last()
            .map_or(n / 2, |(top, k)| top >> (k - 1));
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let from = src.map(|s| &s[off..off + blk]);
            inv_first3(block, from, n + off, &self.inv_w, &self.inv_wq, c);
            let mut t = 8;
            while t < lowest {
                layer::<false, N>(block, t, (n + off) / (2 * t), &self.inv_w, &self.inv_wq, c);
                t *= 2;
            }
        }
        for (top, k) in self.outer_passes().rev() {
            self.outer_pass::<false, N>(a, top, k, None, c);
        }
    }

    /// The `k` ≤ 3 layers of half-size `top`, top/2, …, top/2^(k−1) as one
    /// pass over `a` (radix 2^k): each 2^k vectors spaced by the narrowest
    /// half-size go through all of them in registers. Forward from `top`
    /// down, reading lift(x) when `lifted` is (x, how); inverse up to `top`,
    /// and when that is n/2, with n⁻¹ folded in and canonical outputs.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn outer_pass<const FWD: bool, const N: bool>(
        &self,
        a: &mut [u64],
        top: usize,
        k: u32,
        lifted: Option<(&[u64], Lift)>,
        c: &Arith<N>,
    ) {
        macro_rules! by_k {
            ($edge:literal, $src:expr, $map:expr) => {
                match k {
                    1 => self.radix_pass::<1, FWD, N, $edge>(a, top, $src, $map, c),
                    2 => self.radix_pass::<2, FWD, N, $edge>(a, top, $src, $map, c),
                    _ => self.radix_pass::<3, FWD, N, $edge>(a, top, $src, $map, c),
                }
            };
        }
        let p = self.p;
        match lifted {
            // The lifted first pass: values above q/2 gain p − q (wrapping:
            // q may exceed p) …
            Some((x, Lift::Add { q })) => {
                let (half, shift) = (splat(q / 2), splat(p.wrapping_sub(q)));
                by_k!(true, x, |v| _mm512_mask_add_epi64(
                    v,
                    _mm512_cmpgt_epu64_mask(v, half),
                    v,
                    shift
                ))
            }
            // … or fold ([`FoldedLift`]: [0, 2p)) and, above q/2, add
            // 2p − (q mod p): in [0, 4p), the forward's lazy range.
            Some((x, Lift::Fold(f))) => {
                let up = splat(2 * p - f.q() % p);
                by_k!(true, x, |v| {
                    let (r, big) = f.partial(v);
                    _mm512_mask_add_epi64(r, big, r, up)
                })
            }
            None if !FWD && 2 * top == self.n => by_k!(true, &[], |v| v),
            None => by_k!(false, &[], |v| v),
        }
    }

    /// [`Harvey::outer_pass`] for K layers; `lift` maps the vectors read
    /// from `x` in the forward's first pass (EDGE), which in the inverse
    /// marks the last.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn radix_pass<const K: usize, const FWD: bool, const N: bool, const EDGE: bool>(
        &self,
        a: &mut [u64],
        top: usize,
        x: &[u64],
        lift: impl Fn(__m512i) -> __m512i,
        c: &Arith<N>,
    ) {
        let n = self.n;
        let (tw, twq) = if FWD {
            (&self.fwd_w, &self.fwd_wq)
        } else {
            (&self.inv_w, &self.inv_wq)
        };
        let span = top >> (K - 1);
        // The edge passes: the forward's first reads lift(x), the inverse's
        // last scales by n⁻¹.
        let ends = !FWD && EDGE;
        let (ni, last) = (
            c.twiddle(self.n_inv, self.n_inv_q),
            c.twiddle(self.inv_w[1], self.inv_wq[1]),
        );
        for g in (0..n).step_by(2 * top) {
            // Layer l's twiddles, by group r within this top group (the
            // forward's 2^l groups, the inverse's 2^(K−1−l)).
            let tws: [[Twiddle; 4]; 3] = std::array::from_fn(|l| {
                std::array::from_fn(|r| {
                    let t = if FWD { top >> l } else { span << l };
                    let i = (n + g) / (2 * t) + r;
                    let i = if l < K && i < n { i } else { 0 };
                    c.twiddle(tw[i], twq[i])
                })
            });
            for j in (0..span).step_by(8) {
                let mut v = [_mm512_setzero_si512(); 8];
                for (m, vm) in v.iter_mut().enumerate().take(1 << K) {
                    let at = g + j + m * span;
                    *vm = if FWD && EDGE {
                        lift(load(x, at))
                    } else {
                        load(a, at)
                    };
                }
                for (l, tl) in tws.iter().enumerate().take(K) {
                    // Partners d vectors apart; group r within the top group.
                    let d = if FWD { 1 << (K - 1 - l) } else { 1 << l };
                    for m in 0..1 << K {
                        if m & d != 0 {
                            continue;
                        }
                        let r = if FWD { m >> (K - l) } else { m >> (l + 1) };
                        let (z0, z1) = (v[m], v[m + d]);
                        (v[m], v[m + d]) = if ends && l == K - 1 {
                            let s = _mm512_add_epi64(z0, z1);
                            let e = _mm512_add_epi64(_mm512_sub_epi64(z0, z1), c.bp);
                            (
                                c.canonical_product(c.mul_lazy(s, &ni)),
                                c.canonical_product(c.mul_lazy(e, &last)),
                            )
                        } else if FWD {
                            c.fwd_bf(z0, z1, &tl[r])
                        } else {
                            c.inv_bf(z0, z1, &tl[r])
                        };
                    }
                }
                for (m, &vm) in v.iter().enumerate().take(1 << K) {
                    store(a, g + j + m * span, vm);
                }
            }
        }
    }
}

/// How a forward first pass lifts a single-prime source (x < q) to p.
#[derive(Clone, Copy)]
enum Lift {
    /// q/2 < p: values above q/2 gain p − q.
    Add { q: u64 },
    /// A wide q onto the 52-bit width.
    Fold(FoldedLift),
}

/// A twiddle broadcast with its Shoup constant; `wq_hi` (64-bit width
/// only) holds the constant's high half in its low 32 bits.
pub(super) struct Twiddle {
    w: __m512i,
    wq: __m512i,
    wq_hi: __m512i,
}

/// The butterflies' arithmetic modulo p: the 52-bit (IFMA) products if
/// `NARROW`, else the 64-bit ones (see the module doc), with the broadcast
/// moduli of their lazy ranges.
pub(super) struct Arith<const NARROW: bool> {
    p: __m512i,
    two_p: __m512i,
    /// B·p, B = 2 (narrow) or 4.
    bp: __m512i,
    /// 2^52 − p (narrow only).
    neg_p: __m512i,
}

impl<const NARROW: bool> Arith<NARROW> {
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn new(p: u64) -> Self {
        Arith {
            p: splat(p),
            two_p: splat(2 * p),
            bp: splat(if NARROW { 2 } else { 4 } * p),
            neg_p: splat((1u64 << 52).wrapping_sub(p)),
        }
    }

    /// Broadcasts of w and its Shoup constant wq (all lanes alike or not).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn twiddle_vec(&self, w: __m512i, wq: __m512i) -> Twiddle {
        // The multiplies read only the low 32 bits: a shift will do.
        let wq_hi = if NARROW {
            wq
        } else {
            _mm512_srli_epi64::<32>(wq)
        };
        Twiddle { w, wq, wq_hi }
    }

    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn twiddle(&self, w: u64, wq: u64) -> Twiddle {
        let (w, wq) = (splat(w), splat(wq));
        let wq_hi = if NARROW { wq } else { swap_halves(wq) };
        Twiddle { w, wq, wq_hi }
    }

    /// y·w mod p lazily in [0, B·p), for y < 2B·p.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn mul_lazy(&self, y: __m512i, t: &Twiddle) -> __m512i {
        if NARROW {
            // y·w + q·(2^52 − p) ≡ y·w − q·p modulo 2^52.
            let zero = _mm512_setzero_si512();
            let q = _mm512_madd52hi_epu64(zero, y, t.wq);
            let r = _mm512_madd52lo_epu64(_mm512_madd52lo_epu64(zero, y, t.w), q, self.neg_p);
            _mm512_and_si512(r, splat((1 << 52) - 1))
        } else {
            let y_hi = swap_halves(y);
            let hh = _mm512_mul_epu32(y_hi, t.wq_hi);
            let hl = _mm512_mul_epu32(y_hi, t.wq);
            let lh = _mm512_mul_epu32(y, t.wq_hi);
            let q = _mm512_add_epi64(hh, _mm512_add_epi64(shr32(hl), shr32(lh)));
            _mm512_sub_epi64(_mm512_mullo_epi64(y, t.w), _mm512_mullo_epi64(q, self.p))
        }
    }

    /// Cooley–Tukey butterfly on [0, 2B·p) values.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn fwd_bf(&self, z0: __m512i, z1: __m512i, t: &Twiddle) -> (__m512i, __m512i) {
        let z0 = reduce(z0, self.bp);
        let t = self.mul_lazy(z1, t);
        (
            _mm512_add_epi64(z0, t),
            _mm512_add_epi64(_mm512_sub_epi64(z0, t), self.bp),
        )
    }

    /// Gentleman–Sande butterfly on [0, B·p) values.
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn inv_bf(&self, z0: __m512i, z1: __m512i, t: &Twiddle) -> (__m512i, __m512i) {
        let y0 = reduce(_mm512_add_epi64(z0, z1), self.bp);
        let d = _mm512_add_epi64(_mm512_sub_epi64(z0, z1), self.bp);
        (y0, self.mul_lazy(d, t))
    }

    /// A product's [0, B·p) → [0, p).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn canonical_product(&self, x: __m512i) -> __m512i {
        let x = if NARROW { x } else { reduce(x, self.two_p) };
        reduce(x, self.p)
    }

    /// A forward value's [0, 2B·p) → [0, p).
    #[inline]
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
    fn canonical(&self, x: __m512i) -> __m512i {
        self.canonical_product(reduce(x, self.bp))
    }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn splat(x: u64) -> __m512i {
    _mm512_set1_epi64(x as i64)
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn load(s: &[u64], i: usize) -> __m512i {
    assert!(i + 8 <= s.len());
    // SAFETY: the assert keeps the 8 lanes read inside `s`; unaligned load.
    unsafe { _mm512_loadu_si512(s.as_ptr().add(i).cast()) }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn store(s: &mut [u64], i: usize, v: __m512i) {
    assert!(i + 8 <= s.len());
    // SAFETY: the assert keeps the 8 lanes written inside `s`; unaligned store.
    unsafe { _mm512_storeu_si512(s.as_mut_ptr().add(i).cast(), v) }
}

/// x mod⁺ m: x − m if x ≥ m, else x (for x < 2m).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn reduce(x: __m512i, m: __m512i) -> __m512i {
    _mm512_min_epu64(x, _mm512_sub_epi64(x, m))
}

/// Swaps the 32-bit halves of each lane.
///
/// Inline assembly on purpose: LLVM rewrites the equivalent intrinsic
/// shuffles into 512-bit shifts, which run on port 0 only, while `vpshufd`
/// runs on port 5, which the butterfly leaves less busy.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn swap_halves(x: __m512i) -> __m512i {
    let r: __m512i;
    // SAFETY: a register-only AVX-512F shuffle (within this function's
    // target features); touches no memory, stack or flags.
    unsafe {
        core::arch::asm!(
            "vpshufd {r}, {x}, 0xb1",
            r = lateout(zmm_reg) r,
            x = in(zmm_reg) x,
            options(pure, nomem, nostack, preserves_flags),
        );
    }
    r
}

/// x >> 32 per lane, as a port-5 byte shuffle (see [`swap_halves`]).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn shr32(x: __m512i) -> __m512i {
    // Per 128-bit lane: bytes 4..8 → 0..4 and 12..16 → 8..12; index bytes
    // with bit 7 set zero the rest.
    let idx = _mm512_set4_epi32(-1, 0x0f0e_0d0c, -1, 0x0706_0504);
    let r: __m512i;
    // SAFETY: a register-only AVX-512BW shuffle (within this function's
    // target features); touches no memory, stack or flags.
    unsafe {
        core::arch::asm!(
            "vpshufb {r}, {x}, {i}",
            r = lateout(zmm_reg) r,
            x = in(zmm_reg) x,
            i = in(zmm_reg) idx,
            options(pure, nomem, nostack, preserves_flags),
        );
    }
    r
}

/// One layer of half-size t ≥ 8 over `a` (forward butterflies if `FWD`,
/// else inverse ones); group i uses twiddle `base + i`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512ifma")]
fn layer<const FWD: bool, const N: bool>(
    a: &mut [u64],
    t: usize,
    base: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Arith<N>,
) {
    for (i, group) in a.chunks_exact_mut(2 * t).enumerate() {
        let w = c.twiddle(tw[base + i], twq[base + i]);
        let (lo, hi) = group.split_at_mut(t);
        for j in (0..t).step_by(8) {
            let (x, y) = if FWD {
                c.fwd_bf(load(lo, j), load(hi, j), &w)
            } else {
                c.inv_bf(load(lo, j), load(hi, j), &w)
            };
            store(lo, j, x);
            store(hi, j, y);
        }
    }
}
