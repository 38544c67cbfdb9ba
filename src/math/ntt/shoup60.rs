//! An AVX-512 (F + DQ + BW) negacyclic NTT for primes p < 2^61 with a cheaper,
//! *approximate* Shoup quotient; used for the 60-bit primes where tfhe-ntt
//! has no IFMA path and emulates the full 64×64→128 high product.
//!
//! Shoup: for w < p and w' = ⌊w·2^64/p⌋, q = ⌊y·w'/2^64⌋ gives
//! y·w − q·p ∈ [0, 2p) for every y < 2^64. We compute instead
//! q̃ = y_h·w'_h + ⌊y_h·w'_l/2^32⌋ + ⌊y_l·w'_h/2^32⌋ (32-bit halves), three
//! `_mm512_mul_epu32` and no carries. The dropped terms (two fractional
//! parts and y_l·w'_l/2^64) sum to < 3, so q − q̃ ∈ {0, 1, 2} and
//! t̃ = y·w − q̃·p ∈ [0, 4p). As 4p < 2^63, t̃ computed with wrapping 64-bit
//! products (`_mm512_mullo_epi64`) is exact.
//!
//! Lazy ranges (p < 2^61, so 8p < 2^64 and nothing wraps):
//! * forward (Cooley–Tukey): every value stays in [0, 8p). A butterfly takes
//!   z0, z1 < 8p, reduces z0 once to [0, 4p), t̃ = z1·w ∈ [0, 4p), and
//!   outputs z0 + t̃ < 8p and z0 − t̃ + 4p ∈ (0, 8p). The last layer reduces
//!   to [0, p).
//! * inverse (Gentleman–Sande): every value stays in [0, 4p). z0 + z1 < 8p is
//!   reduced once to [0, 4p); (z0 − z1 + 4p) ∈ (0, 8p) times w is in [0, 4p).
//!   The last layer also multiplies by n⁻¹ (folded into its twiddles) and
//!   reduces to [0, p).
//!
//! Outputs are canonical, so with the same ψ and order they equal
//! tfhe-ntt's bit for bit. Layers whose span fits in L1 run block by block;
//! the last three (forward) or first three (inverse), whose partners share
//! a vector, regroup lanes by permutation ([`registers`]).

mod registers;

use crate::math::modular::Modulus;
use core::arch::x86_64::*;
use registers::{fwd_last3, inv_first3};

/// Elements per cache block (16 KiB) for the inner layers.
const BLOCK: usize = 2048;

/// Twiddles ψ^(±bitrev(k)) with their Shoup constants, per transform direction.
pub(super) struct Shoup60 {
    n: usize,
    p: u64,
    fwd_w: Vec<u64>,
    fwd_wq: Vec<u64>,
    /// Entry 1 (the last layer's twiddle) includes the factor n⁻¹.
    inv_w: Vec<u64>,
    inv_wq: Vec<u64>,
    n_inv: u64,
    n_inv_q: u64,
}

/// AVX-512 F + DQ (the crate's check) plus BW, for the byte shuffle.
fn avx512bw_available() -> bool {
    super::super::simd::avx512_available() && std::is_x86_feature_detected!("avx512bw")
}

fn shoup_const(w: u64, p: u64) -> u64 {
    (((w as u128) << 64) / p as u128) as u64
}

impl Shoup60 {
    /// Tables for size n ≥ 16 modulo p < 2^61 with primitive 2n-th root ψ;
    /// `None` when the kernel cannot run (size, modulus, or CPU).
    pub(super) fn new(n: usize, m: &Modulus, psi: u64) -> Option<Self> {
        let p = m.value();
        if n < 16 || !n.is_power_of_two() || p >= 1 << 61 || !avx512bw_available() {
            return None;
        }
        let bits = n.trailing_zeros();
        let psi_inv = m.inv(psi)?;
        let n_inv = m.inv(n as u64)?;
        let table = |root: u64| -> Vec<u64> {
            (0..n)
                .map(|k| m.pow(root, super::bitrev(k, bits) as u64))
                .collect()
        };
        let fwd_w = table(psi);
        let mut inv_w = table(psi_inv);
        inv_w[1] = m.mul(inv_w[1], n_inv);
        let consts = |w: &[u64]| w.iter().map(|&x| shoup_const(x, p)).collect();
        Some(Shoup60 {
            n,
            p,
            fwd_wq: consts(&fwd_w),
            inv_wq: consts(&inv_w),
            fwd_w,
            inv_w,
            n_inv,
            n_inv_q: shoup_const(n_inv, p),
        })
    }

    /// Coefficients (< p) → evaluations in bit-reversed order, canonical.
    pub(super) fn fwd(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        // SAFETY: `new` checked AVX-512 F, DQ and BW at run time.
        unsafe { self.fwd_avx512(a) }
    }

    /// out ← fwd(lift(x)) for residues x < q with q/2 < p, where lift is
    /// the centered residue brought to p (x, or x − q + p above q/2): the
    /// lift runs inside the first layer instead of as its own pass.
    pub(super) fn fwd_lifted(&self, out: &mut [u64], x: &[u64], q: u64) {
        assert!(out.len() == self.n && x.len() == self.n && q / 2 < self.p);
        // SAFETY: `new` checked AVX-512 F, DQ and BW at run time.
        unsafe { self.fwd_lifted_avx512(out, x, q) }
    }

    /// Evaluations (< p, bit-reversed) → coefficients divided by n, canonical.
    pub(super) fn inv(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        // SAFETY: `new` checked AVX-512 F, DQ and BW at run time.
        unsafe { self.inv_avx512(a, None) }
    }

    /// out ← inv(src), reading src only in the first pass.
    pub(super) fn inv_into(&self, out: &mut [u64], src: &[u64]) {
        assert!(out.len() == self.n && src.len() == self.n);
        // SAFETY: `new` checked AVX-512 F, DQ and BW at run time.
        unsafe { self.inv_avx512(out, Some(src)) }
    }

    #[target_feature(enable = "avx512f,avx512dq,avx512bw")]
    fn fwd_avx512(&self, a: &mut [u64]) {
        let c = Consts::new(self.p);
        let t = self.n / 2;
        layer::<true>(a, t, 1, &self.fwd_w, &self.fwd_wq, &c);
        self.fwd_from_second_layer(a, &c);
    }

    /// Every forward layer after the first (t = n/2).
    #[target_feature(enable = "avx512f,avx512dq,avx512bw")]
    fn fwd_from_second_layer(&self, a: &mut [u64], c: &Consts) {
        let n = self.n;
        let blk = BLOCK.min(n);
        let mut t = n / 4;
        while 2 * t > blk {
            layer::<true>(a, t, n / (2 * t), &self.fwd_w, &self.fwd_wq, c);
            t /= 2;
        }
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let mut t = blk.min(n / 2) / 2;
            while t >= 8 {
                layer::<true>(block, t, (n + off) / (2 * t), &self.fwd_w, &self.fwd_wq, c);
                t /= 2;
            }
            fwd_last3(block, n + off, &self.fwd_w, &self.fwd_wq, c);
        }
    }

    #[target_feature(enable = "avx512f,avx512dq,avx512bw")]
    fn fwd_lifted_avx512(&self, out: &mut [u64], x: &[u64], q: u64) {
        let n = self.n;
        let c = Consts::new(self.p);
        // Values above q/2 gain p − q (wrapping: q may exceed p).
        let (half, shift) = (splat(q / 2), splat(self.p.wrapping_sub(q)));
        let lift =
            |v: __m512i| _mm512_mask_add_epi64(v, _mm512_cmpgt_epu64_mask(v, half), v, shift);
        let (w, wq) = (splat(self.fwd_w[1]), splat(self.fwd_wq[1]));
        let wq_hi = swap_halves(wq);
        let t = n / 2;
        let (lo, hi) = out.split_at_mut(t);
        for j in (0..t).step_by(8) {
            let (y0, y1) = fwd_bf(lift(load(x, j)), lift(load(x, t + j)), w, wq, wq_hi, &c);
            store(lo, j, y0);
            store(hi, j, y1);
        }
        self.fwd_from_second_layer(out, &c);
    }

    #[target_feature(enable = "avx512f,avx512dq,avx512bw")]
    fn inv_avx512(&self, a: &mut [u64], src: Option<&[u64]>) {
        let n = self.n;
        let c = Consts::new(self.p);
        let blk = BLOCK.min(n);
        let mut t = 8;
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let from = src.map(|s| &s[off..off + blk]);
            inv_first3(block, from, n + off, &self.inv_w, &self.inv_wq, &c);
            t = 8;
            while t < blk && 2 * t < n {
                layer::<false>(block, t, (n + off) / (2 * t), &self.inv_w, &self.inv_wq, &c);
                t *= 2;
            }
        }
        while 2 * t < n {
            layer::<false>(a, t, n / (2 * t), &self.inv_w, &self.inv_wq, &c);
            t *= 2;
        }
        inv_last_layer(a, self, &c);
    }
}

/// Broadcast moduli.
struct Consts {
    p: __m512i,
    two_p: __m512i,
    four_p: __m512i,
}

impl Consts {
    #[target_feature(enable = "avx512f,avx512dq,avx512bw")]
    fn new(p: u64) -> Self {
        Consts {
            p: splat(p),
            two_p: splat(2 * p),
            four_p: splat(4 * p),
        }
    }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn splat(x: u64) -> __m512i {
    _mm512_set1_epi64(x as i64)
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn load(s: &[u64], i: usize) -> __m512i {
    assert!(i + 8 <= s.len());
    // SAFETY: the assert keeps the 8 lanes read inside `s`; unaligned load.
    unsafe { _mm512_loadu_si512(s.as_ptr().add(i).cast()) }
}

#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn store(s: &mut [u64], i: usize, v: __m512i) {
    assert!(i + 8 <= s.len());
    // SAFETY: the assert keeps the 8 lanes written inside `s`; unaligned store.
    unsafe { _mm512_storeu_si512(s.as_mut_ptr().add(i).cast(), v) }
}

/// x mod⁺ m: x − m if x ≥ m, else x (for x < 2m).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn reduce(x: __m512i, m: __m512i) -> __m512i {
    _mm512_min_epu64(x, _mm512_sub_epi64(x, m))
}

/// y·w mod p lazily in [0, 4p) for any y < 2^64 (see the module doc);
/// `wq_hi` holds the high half of w' in its low 32 bits (halves swapped or
/// shifted: only those bits are read).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn mul_lazy(y: __m512i, w: __m512i, wq: __m512i, wq_hi: __m512i, p: __m512i) -> __m512i {
    let y_hi = swap_halves(y);
    let hh = _mm512_mul_epu32(y_hi, wq_hi);
    let hl = _mm512_mul_epu32(y_hi, wq);
    let lh = _mm512_mul_epu32(y, wq_hi);
    let q = _mm512_add_epi64(hh, _mm512_add_epi64(shr32(hl), shr32(lh)));
    _mm512_sub_epi64(_mm512_mullo_epi64(y, w), _mm512_mullo_epi64(q, p))
}

/// Swaps the 32-bit halves of each lane.
///
/// Inline assembly on purpose: LLVM rewrites the equivalent intrinsic
/// shuffles into 512-bit shifts, which share port 0 with the multiplies
/// (the bottleneck here), while `vpshufd` runs on port 5.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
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
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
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

/// Cooley–Tukey butterfly on [0, 8p) values.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn fwd_bf(
    z0: __m512i,
    z1: __m512i,
    w: __m512i,
    wq: __m512i,
    wq_hi: __m512i,
    c: &Consts,
) -> (__m512i, __m512i) {
    let z0 = reduce(z0, c.four_p);
    let t = mul_lazy(z1, w, wq, wq_hi, c.p);
    (
        _mm512_add_epi64(z0, t),
        _mm512_add_epi64(_mm512_sub_epi64(z0, t), c.four_p),
    )
}

/// Gentleman–Sande butterfly on [0, 4p) values.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn inv_bf(
    z0: __m512i,
    z1: __m512i,
    w: __m512i,
    wq: __m512i,
    wq_hi: __m512i,
    c: &Consts,
) -> (__m512i, __m512i) {
    let y0 = reduce(_mm512_add_epi64(z0, z1), c.four_p);
    let d = _mm512_add_epi64(_mm512_sub_epi64(z0, z1), c.four_p);
    (y0, mul_lazy(d, w, wq, wq_hi, c.p))
}

/// [0, 8p) → [0, p).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn canonical8(x: __m512i, c: &Consts) -> __m512i {
    reduce(reduce(reduce(x, c.four_p), c.two_p), c.p)
}

/// One layer of half-size t ≥ 8 over `a` (forward butterflies if `FWD`,
/// else inverse ones); group i uses twiddle `base + i`.
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn layer<const FWD: bool>(
    a: &mut [u64],
    t: usize,
    base: usize,
    tw: &[u64],
    twq: &[u64],
    c: &Consts,
) {
    for (i, group) in a.chunks_exact_mut(2 * t).enumerate() {
        let (w, wq) = (splat(tw[base + i]), splat(twq[base + i]));
        let wq_hi = swap_halves(wq);
        let (lo, hi) = group.split_at_mut(t);
        for j in (0..t).step_by(8) {
            let (x, y) = if FWD {
                fwd_bf(load(lo, j), load(hi, j), w, wq, wq_hi, c)
            } else {
                inv_bf(load(lo, j), load(hi, j), w, wq, wq_hi, c)
            };
            store(lo, j, x);
            store(hi, j, y);
        }
    }
}

/// The inverse's last layer (t = n/2): y0 = (z0 + z1)·n⁻¹ and
/// y1 = (z0 − z1)·ψ^(−bitrev(1))·n⁻¹, both reduced to [0, p).
#[inline]
#[target_feature(enable = "avx512f,avx512dq,avx512bw")]
fn inv_last_layer(a: &mut [u64], plan: &Shoup60, c: &Consts) {
    let t = plan.n / 2;
    let (ni, niq) = (splat(plan.n_inv), splat(plan.n_inv_q));
    let niq_hi = swap_halves(niq);
    let (w, wq) = (splat(plan.inv_w[1]), splat(plan.inv_wq[1]));
    let wq_hi = swap_halves(wq);
    let (lo, hi) = a.split_at_mut(t);
    for j in (0..t).step_by(8) {
        let (z0, z1) = (load(lo, j), load(hi, j));
        let s = _mm512_add_epi64(z0, z1);
        let d = _mm512_add_epi64(_mm512_sub_epi64(z0, z1), c.four_p);
        let y0 = mul_lazy(s, ni, niq, niq_hi, c.p);
        let y1 = mul_lazy(d, w, wq, wq_hi, c.p);
        store(lo, j, reduce(reduce(y0, c.two_p), c.p));
        store(hi, j, reduce(reduce(y1, c.two_p), c.p));
    }
}
