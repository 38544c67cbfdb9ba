//! Our AVX2 negacyclic NTT (the `avx2` class), one schedule over two
//! modular products chosen by measurement against tfhe-ntt's AVX2 plans:
//!
//! * FP64 (`Arith<false>`), p < 2^45: fused multiply-adds on signed lazy
//!   doubles. AVX2 has no 64-bit integer multiply, and its 32×32 partial
//!   products cost three to four multiplies per 64-bit one, while the FMA
//!   units take two double products per cycle.
//! * Shoup (`Arith<true>`), the other primes below 2^60: Harvey's
//!   butterflies on u64 with the approximate Shoup quotient of
//!   `simd/avx2.rs` (three 32×32 multiplies, at most two short), values
//!   lazily in [0, 8p).
//!
//! **FP64.** Values are doubles that are exact integers, *signed* and
//! lazily reduced: congruent to the true residue modulo p, with magnitude
//! below a tracked bound. The modular product of z (|z| ≤ M < 2^49) and a
//! canonical twiddle w < p < 2^45:
//!
//! * h = fl(z·w) and l = z·w − h (one `fmsub`, exact: the error of a
//!   product is a double), |l| ≤ |h|·2^-53 ≤ M·p·2^-53 < p/16;
//! * q = round(fl(h·fl(1/p))), within 1/2 + M·2^-52 < 0.63 of h/p;
//! * r = (h − q·p) + l: the `fnmadd` is exact (an integer below 0.63p), and
//!   so is the sum, |r| < 0.7p, r ≡ z·w (mod p).
//!
//! Forward (Cooley–Tukey): z0 ± z1·w, no reduction at all; from inputs below
//! B0·p (B0 = 1, or 3 for a folded lift) every layer adds at most 0.7p, so
//! M = (log2 n + 3)·p < 2^49 bounds every value, and all sums are exact.
//! Inverse (Gentleman–Sande): z0 + z1 is reduced (z − round(z/p)·p, |·| ≤
//! p/2 + 1) and (z0 − z1)·w is a product, so every value stays below 0.7p;
//! the last layer multiplies both outputs by n⁻¹ (folded into its twiddle).
//!
//! **Shoup.** t = y·w − q̃·p ∈ [0, 4p) for any y < 2^64 (wrapping
//! products, exact as 4p < 2^63), left unreduced. Forward: z0, z1 < 8p, z0
//! reduced to [0, 4p), outputs z0 + t and z0 − t + 4p, both below 8p;
//! inverse: values below 4p, the sum reduced once and the difference
//! (+ 4p) multiplied. p < 2^60 keeps 8p below 2^63, where AVX2's signed
//! compares are right.
//!
//! Outputs of both are made canonical, so they equal tfhe-ntt's bit for
//! bit. Schedule: the layers wider than an L1 block (16 KiB) run as passes
//! over the whole polynomial, two layers per pass (radix 4); then each
//! block runs its remaining layers in L1, the last two (partners in the
//! same vector) regrouped by 128-bit and 64-bit lane shuffles. The
//! forward's first pass converts (or lifts) the u64 input, its last
//! converts back; the inverse mirrors that.

use crate::math::modular::Modulus;
use crate::math::simd::avx2::{cond_sub, mul_sub_lo, splat as splat_u64};
use core::arch::x86_64::*;

/// Elements per cache block (16 KiB) for the inner layers.
const BLOCK: usize = 2048;

/// Below this bound a prime takes the FP64 products.
pub(super) const FP_MODULUS: u64 = 1 << 45;

/// Below this bound a prime the FP64 products do not take takes the Shoup
/// ones: 8p < 2^63.
pub(super) const SHOUP_MODULUS: u64 = 1 << 60;

/// Bound on every FP64 intermediate magnitude (see the module doc).
const MAX_VALUE: f64 = (1u64 << 49) as f64;

/// Twiddles ψ^(±bitrev(k)) per direction, as doubles (FP64) or as words
/// with their Shoup constants ⌊w·2^64/p⌋.
pub(super) struct Avx2Ntt {
    n: usize,
    p: u64,
    wide: bool,
    fwd_w: Vec<u64>,
    fwd_wq: Vec<u64>,
    /// Entry 1 (the last layer's twiddle) includes the factor n⁻¹.
    inv_w: Vec<u64>,
    inv_wq: Vec<u64>,
    /// n⁻¹ and, for FP64's folded lift, 2^32 mod p, in the same forms.
    n_inv: [u64; 2],
    two32: u64,
}

/// How the forward's first pass reads a single-prime source x < q.
#[derive(Clone, Copy)]
enum Lift {
    /// The input is already a residue modulo p.
    None,
    /// q/2 < p: the centered residue x − q·[x > q/2] (FP64: itself, |·| ≤
    /// q/2 < p; Shoup: + p, wrapping, so in [0, p)).
    Center { half: u64, q: u64 },
    /// FP64, q < 2^62 with q > 2p: x_h·(2^32 mod p) + x_l − (q mod p)·[x >
    /// q/2], below 0.7p + 2^32 + p < 3p (p > 2^32).
    Fold { half: u64, qp: u64 },
}

/// Whether the kernel takes size n and prime p: n ≥ 16 a power of two and
/// p < [`SHOUP_MODULUS`] (FP64 products where [`fp_takes`], else Shoup).
pub(super) fn takes(n: usize, p: u64) -> bool {
    n >= 16 && n.is_power_of_two() && p < SHOUP_MODULUS
}

/// Whether the FP64 bounds hold: p < [`FP_MODULUS`] and (log2 n + 3)·p < 2^49.
fn fp_takes(n: usize, p: u64) -> bool {
    p < FP_MODULUS && ((n.trailing_zeros() + 3) as f64) * (p as f64) < MAX_VALUE
}

/// AVX2 + FMA in force (the `avx2` class, not a wider one).
pub(super) fn kernel_available() -> bool {
    crate::math::simd::SimdClass::active() == crate::math::simd::SimdClass::Avx2
}

/// Calls the kernel `$f` for the plan's arithmetic.
macro_rules! by_width {
    ($plan:expr, $f:ident($($arg:expr),*)) => {
        // SAFETY: `Avx2Ntt::new` checked that the AVX2 class is in force.
        unsafe {
            if $plan.wide {
                $plan.$f::<true>($($arg),*)
            } else {
                $plan.$f::<false>($($arg),*)
            }
        }
    };
}

impl Avx2Ntt {
    /// Tables for size n modulo p ([`takes`]) with primitive 2n-th root ψ;
    /// `None` when the kernel cannot run (size, modulus, or class).
    pub(super) fn new(n: usize, m: &Modulus, psi: u64) -> Option<Self> {
        let p = m.value();
        if !takes(n, p) || !kernel_available() {
            return None;
        }
        let wide = !fp_takes(n, p);
        let (fwd, inv, n_inv) = super::bitrev_twiddles(n, m, psi)?;
        let shoup = |w: u64| (((w as u128) << 64) / p as u128) as u64;
        // FP64 keeps doubles, and no Shoup constants.
        let form = |w: u64| if wide { w } else { (w as f64).to_bits() };
        let consts = |ws: &[u64]| -> Vec<u64> {
            if wide {
                ws.iter().map(|&w| shoup(w)).collect()
            } else {
                Vec::new()
            }
        };
        Some(Avx2Ntt {
            n,
            p,
            wide,
            fwd_wq: consts(&fwd),
            inv_wq: consts(&inv),
            fwd_w: fwd.into_iter().map(form).collect(),
            inv_w: inv.into_iter().map(form).collect(),
            n_inv: [form(n_inv), shoup(n_inv)],
            two32: form(m.reduce(1 << 32)),
        })
    }

    /// Whether the plan runs the Shoup products (else FP64).
    pub(super) fn wide(&self) -> bool {
        self.wide
    }

    /// Coefficients (< p) → evaluations in bit-reversed order, canonical.
    pub(super) fn fwd(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        by_width!(self, fwd_avx2(a, None, Lift::None))
    }

    /// How the first pass lifts residues modulo q, if it can.
    fn lift_from(&self, q: u64) -> Option<Lift> {
        let p = self.p;
        if q / 2 < p {
            Some(Lift::Center { half: q / 2, q })
        } else if !self.wide && q < 1 << 62 && p > 1 << 32 {
            Some(Lift::Fold {
                half: q / 2,
                qp: q % p,
            })
        } else {
            None
        }
    }

    /// Whether [`Avx2Ntt::fwd_lifted`] takes residues modulo q.
    pub(super) fn lifts(&self, q: u64) -> bool {
        self.lift_from(q).is_some()
    }

    /// out ← fwd(lift(x)) for residues x < q ([`Avx2Ntt::lifts`]), lift the
    /// centered residue brought to p, inside the first pass.
    pub(super) fn fwd_lifted(&self, out: &mut [u64], x: &[u64], q: u64) {
        let lift = self.lift_from(q).expect("fwd_lifted needs `lifts(q)`");
        assert!(out.len() == self.n && x.len() == self.n);
        by_width!(self, fwd_avx2(out, Some(x), lift))
    }

    /// Evaluations (< p, bit-reversed) → coefficients divided by n, canonical.
    pub(super) fn inv(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        by_width!(self, inv_avx2(a, None))
    }

    /// out ← inv(src), reading src only in the first pass.
    pub(super) fn inv_into(&self, out: &mut [u64], src: &[u64]) {
        assert!(out.len() == self.n && src.len() == self.n);
        by_width!(self, inv_avx2(out, Some(src)))
    }

    #[target_feature(enable = "avx2,fma")]
    fn fwd_avx2<const W: bool>(&self, a: &mut [u64], src: Option<&[u64]>, lift: Lift) {
        let (n, c) = (self.n, Arith::<W>::new(self.p, self.two32));
        let (tw, twq) = (&self.fwd_w[..], &self.fwd_wq[..]);
        let blk = BLOCK.min(n);
        let mut t = n / 2;
        let mut first = true;
        // Outer layers (groups wider than a block), two per pass.
        while t >= blk {
            let from = if first { src.unwrap_or(&[]) } else { &[] };
            let read = |a: &[u64], i: usize| {
                if first {
                    c.input(load_u64(if src.is_some() { from } else { a }, i), lift)
                } else {
                    load_f(a, i)
                }
            };
            if t / 2 >= blk {
                for g in (0..n).step_by(2 * t) {
                    let k = (n + g) / (2 * t);
                    let w0 = c.twiddle(tw, twq, k);
                    let (w1, w2) = (c.twiddle(tw, twq, 2 * k), c.twiddle(tw, twq, 2 * k + 1));
                    let h = t / 2;
                    for j in (g..g + h).step_by(4) {
                        let (v0, v1) = (read(a, j), read(a, j + h));
                        let (v2, v3) = (read(a, j + t), read(a, j + t + h));
                        let (v0, v2) = c.fwd_bf(v0, v2, &w0);
                        let (v1, v3) = c.fwd_bf(v1, v3, &w0);
                        let (v0, v1) = c.fwd_bf(v0, v1, &w1);
                        let (v2, v3) = c.fwd_bf(v2, v3, &w2);
                        store_f(a, j, v0);
                        store_f(a, j + h, v1);
                        store_f(a, j + t, v2);
                        store_f(a, j + t + h, v3);
                    }
                }
                t /= 4;
            } else {
                for g in (0..n).step_by(2 * t) {
                    let w = c.twiddle(tw, twq, (n + g) / (2 * t));
                    for j in (g..g + t).step_by(4) {
                        let (x, y) = c.fwd_bf(read(a, j), read(a, j + t), &w);
                        store_f(a, j, x);
                        store_f(a, j + t, y);
                    }
                }
                t /= 2;
            }
            first = false;
        }
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let mut t = t;
            while t >= 4 {
                let src_block = if first {
                    src.map(|s| &s[off..off + blk])
                } else {
                    None
                };
                for (i, group) in block.chunks_exact_mut(2 * t).enumerate() {
                    let w = c.twiddle(tw, twq, (n + off) / (2 * t) + i);
                    let base = i * 2 * t;
                    let (lo, hi) = group.split_at_mut(t);
                    for j in (0..t).step_by(4) {
                        let (x, y) = if first {
                            match src_block {
                                Some(s) => (
                                    c.input(load_u64(s, base + j), lift),
                                    c.input(load_u64(s, base + t + j), lift),
                                ),
                                None => (
                                    c.input(load_u64(lo, j), lift),
                                    c.input(load_u64(hi, j), lift),
                                ),
                            }
                        } else {
                            (load_f(lo, j), load_f(hi, j))
                        };
                        let (x, y) = c.fwd_bf(x, y, &w);
                        store_f(lo, j, x);
                        store_f(hi, j, y);
                    }
                }
                t /= 2;
                first = false;
            }
            // The last two layers (t = 2, 1), eight values at a time.
            let (w2, w1) = ((n + off) / 4, (n + off) / 2);
            for s in (0..blk).step_by(8) {
                let (va, vb) = (load_f(block, s), load_f(block, s + 4));
                // t = 2: [a0 a1 b0 b1] against [a2 a3 b2 b3].
                let x = _mm256_permute2f128_pd::<0x20>(va, vb);
                let y = _mm256_permute2f128_pd::<0x31>(va, vb);
                let (x, y) = c.fwd_bf(x, y, &c.twiddle_pair(tw, twq, w2 + s / 4));
                // t = 1: [c0 c2 c4 c6] against [c1 c3 c5 c7].
                let u = _mm256_unpacklo_pd(x, y);
                let v = _mm256_unpackhi_pd(x, y);
                let (u, v) = c.fwd_bf(u, v, &c.twiddle_quad(tw, twq, w1 + s / 2));
                let (u, v) = (c.fwd_output(u), c.fwd_output(v));
                let lo = _mm256_unpacklo_pd(u, v);
                let hi = _mm256_unpackhi_pd(u, v);
                store_f(block, s, _mm256_permute2f128_pd::<0x20>(lo, hi));
                store_f(block, s + 4, _mm256_permute2f128_pd::<0x31>(lo, hi));
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn inv_avx2<const W: bool>(&self, a: &mut [u64], src: Option<&[u64]>) {
        let (n, c) = (self.n, Arith::<W>::new(self.p, self.two32));
        let (tw, twq) = (&self.inv_w[..], &self.inv_wq[..]);
        let blk = BLOCK.min(n);
        let ni = c.twiddle(&self.n_inv[..1], &self.n_inv[1..], 0);
        let w_last = c.twiddle(tw, twq, 1);
        // The last layer (t = n/2) scales by n⁻¹ and writes canonical u64.
        let last = |a: &mut [u64], lo: usize, hi: usize| {
            let (y0, y1) = c.inv_last(load_f(a, lo), load_f(a, hi), &ni, &w_last);
            store_f(a, lo, y0);
            store_f(a, hi, y1);
        };
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let (w1, w2) = ((n + off) / 2, (n + off) / 4);
            for s in (0..blk).step_by(8) {
                let from: &[u64] = match src {
                    Some(x) => &x[off..off + blk],
                    None => block,
                };
                let (va, vb) = (
                    c.inv_input(load_u64(from, s)),
                    c.inv_input(load_u64(from, s + 4)),
                );
                // t = 1: [c0 c2 c4 c6] against [c1 c3 c5 c7].
                let lo = _mm256_permute2f128_pd::<0x20>(va, vb);
                let hi = _mm256_permute2f128_pd::<0x31>(va, vb);
                let u = _mm256_unpacklo_pd(lo, hi);
                let v = _mm256_unpackhi_pd(lo, hi);
                let (u, v) = c.inv_bf(u, v, &c.twiddle_quad(tw, twq, w1 + s / 2));
                // t = 2: [d0 d1 d4 d5] against [d2 d3 d6 d7].
                let x = _mm256_unpacklo_pd(u, v);
                let y = _mm256_unpackhi_pd(u, v);
                let (x, y) = c.inv_bf(x, y, &c.twiddle_pair(tw, twq, w2 + s / 4));
                store_f(block, s, _mm256_permute2f128_pd::<0x20>(x, y));
                store_f(block, s + 4, _mm256_permute2f128_pd::<0x31>(x, y));
            }
            let mut t = 4;
            while t < blk {
                let is_last = 2 * t == n;
                for (i, group) in block.chunks_exact_mut(2 * t).enumerate() {
                    let w = c.twiddle(tw, twq, (n + off) / (2 * t) + i);
                    let (lo, hi) = group.split_at_mut(t);
                    for j in (0..t).step_by(4) {
                        let (x, y) = if is_last {
                            c.inv_last(load_f(lo, j), load_f(hi, j), &ni, &w)
                        } else {
                            c.inv_bf(load_f(lo, j), load_f(hi, j), &w)
                        };
                        store_f(lo, j, x);
                        store_f(hi, j, y);
                    }
                }
                t *= 2;
            }
        }
        // Outer layers, two per pass where two remain before the last one.
        let mut t = blk;
        while t < n {
            if 4 * t < n {
                // Layers t and 2t, neither the last.
                for g in (0..n).step_by(4 * t) {
                    let k = (n + g) / (2 * t);
                    let (w1, w2) = (c.twiddle(tw, twq, k), c.twiddle(tw, twq, k + 1));
                    let w0 = c.twiddle(tw, twq, k / 2);
                    for j in (g..g + t).step_by(4) {
                        let (v0, v1) = (load_f(a, j), load_f(a, j + t));
                        let (v2, v3) = (load_f(a, j + 2 * t), load_f(a, j + 3 * t));
                        let (v0, v1) = c.inv_bf(v0, v1, &w1);
                        let (v2, v3) = c.inv_bf(v2, v3, &w2);
                        let (v0, v2) = c.inv_bf(v0, v2, &w0);
                        let (v1, v3) = c.inv_bf(v1, v3, &w0);
                        store_f(a, j, v0);
                        store_f(a, j + t, v1);
                        store_f(a, j + 2 * t, v2);
                        store_f(a, j + 3 * t, v3);
                    }
                }
                t *= 4;
            } else if 4 * t == n {
                // Layers t and 2t = n/2, the last.
                let (w1, w2) = (c.twiddle(tw, twq, 2), c.twiddle(tw, twq, 3));
                for j in (0..t).step_by(4) {
                    let (v0, v1) = (load_f(a, j), load_f(a, j + t));
                    let (v2, v3) = (load_f(a, j + 2 * t), load_f(a, j + 3 * t));
                    let (v0, v1) = c.inv_bf(v0, v1, &w1);
                    let (v2, v3) = c.inv_bf(v2, v3, &w2);
                    let (v0, v2) = c.inv_last(v0, v2, &ni, &w_last);
                    let (v1, v3) = c.inv_last(v1, v3, &ni, &w_last);
                    store_f(a, j, v0);
                    store_f(a, j + t, v1);
                    store_f(a, j + 2 * t, v2);
                    store_f(a, j + 3 * t, v3);
                }
                t *= 4;
            } else {
                for j in (0..t).step_by(4) {
                    last(a, j, j + t);
                }
                t *= 2;
            }
        }
    }
}

/// A twiddle in every lane (or per lane): w as a double (FP64) or w, w' and
/// their high halves (Shoup).
struct Twiddle {
    w: __m256i,
    w_h: __m256i,
    wq: __m256i,
    wq_h: __m256i,
}

/// The butterflies' arithmetic modulo p: Shoup products on u64 if `WIDE`,
/// else FP64 products on signed integer doubles. Values travel as `__m256d`
/// either way (the Shoup arithmetic reinterprets them).
struct Arith<const WIDE: bool> {
    /// p (as a double for FP64).
    p: __m256d,
    p_inv: __m256d,
    two32: __m256d,
    p_i: __m256i,
    p_h: __m256i,
    two_p: __m256i,
    four_p: __m256i,
}

impl<const WIDE: bool> Arith<WIDE> {
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn new(p: u64, two32: u64) -> Self {
        Arith {
            p: splat(p as f64),
            p_inv: splat(1.0 / p as f64),
            two32: splat(f64::from_bits(two32)),
            p_i: splat_u64(p),
            p_h: splat_u64(p >> 32),
            two_p: splat_u64(2 * p),
            four_p: splat_u64(4 * p),
        }
    }

    /// Entry i of a table, in every lane.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn twiddle(&self, w: &[u64], wq: &[u64], i: usize) -> Twiddle {
        let wv = splat_u64(w[i]);
        if WIDE {
            self.twiddle_vec(wv, splat_u64(wq[i]))
        } else {
            self.twiddle_vec(wv, wv)
        }
    }

    /// Entries [i, i, i + 1, i + 1].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn twiddle_pair(&self, w: &[u64], wq: &[u64], i: usize) -> Twiddle {
        let wv = pair(w, i);
        if WIDE {
            self.twiddle_vec(wv, pair(wq, i))
        } else {
            self.twiddle_vec(wv, wv)
        }
    }

    /// Entries i..i + 4.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn twiddle_quad(&self, w: &[u64], wq: &[u64], i: usize) -> Twiddle {
        let wv = load_u64(w, i);
        if WIDE {
            self.twiddle_vec(wv, load_u64(wq, i))
        } else {
            self.twiddle_vec(wv, wv)
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn twiddle_vec(&self, w: __m256i, wq: __m256i) -> Twiddle {
        Twiddle {
            w,
            w_h: _mm256_srli_epi64::<32>(w),
            wq,
            wq_h: _mm256_srli_epi64::<32>(wq),
        }
    }

    /// FP64: z·w mod p in (−0.7p, 0.7p), for |z| < 2^49 and canonical w.
    /// Shoup: y·w mod p in [0, 4p) for any y.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn mul(&self, z: __m256d, t: &Twiddle) -> __m256d {
        if WIDE {
            let y = _mm256_castpd_si256(z);
            let y_h = _mm256_srli_epi64::<32>(y);
            let q = _mm256_add_epi64(
                _mm256_mul_epu32(y_h, t.wq_h),
                _mm256_add_epi64(
                    _mm256_srli_epi64::<32>(_mm256_mul_epu32(y_h, t.wq)),
                    _mm256_srli_epi64::<32>(_mm256_mul_epu32(y, t.wq_h)),
                ),
            );
            let q_h = _mm256_srli_epi64::<32>(q);
            _mm256_castsi256_pd(mul_sub_lo(y, y_h, t.w, t.w_h, q, q_h, self.p_i, self.p_h))
        } else {
            let w = _mm256_castsi256_pd(t.w);
            let h = _mm256_mul_pd(z, w);
            let l = _mm256_fmsub_pd(z, w, h);
            let q = round(_mm256_mul_pd(h, self.p_inv));
            _mm256_add_pd(_mm256_fnmadd_pd(q, self.p, h), l)
        }
    }

    /// FP64: z mod p in [−p/2 − 1, p/2 + 1], for |z| < 2^49.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn reduce(&self, z: __m256d) -> __m256d {
        _mm256_fnmadd_pd(round(_mm256_mul_pd(z, self.p_inv)), self.p, z)
    }

    /// FP64: z + p where z < 0 (for −p < z < p): canonical.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn positive(&self, z: __m256d) -> __m256d {
        let neg = _mm256_cmp_pd::<_CMP_LT_OQ>(z, _mm256_setzero_pd());
        _mm256_add_pd(z, _mm256_and_pd(neg, self.p))
    }

    /// FP64: a canonical double (an integer in [0, 2^52)) as u64 bits.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn to_u64(&self, z: __m256d) -> __m256d {
        let magic = splat(MAGIC);
        _mm256_xor_pd(_mm256_add_pd(z, magic), magic)
    }

    /// FP64: x < 2^52 as a double, exactly.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn to_f64(&self, x: __m256i) -> __m256d {
        let magic = splat(MAGIC);
        _mm256_sub_pd(_mm256_or_pd(_mm256_castsi256_pd(x), magic), magic)
    }

    /// Cooley–Tukey butterfly on the forward's lazy values.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn fwd_bf(&self, z0: __m256d, z1: __m256d, w: &Twiddle) -> (__m256d, __m256d) {
        let t = self.mul(z1, w);
        if WIDE {
            let (z0, t) = (
                cond_sub(_mm256_castpd_si256(z0), self.four_p),
                _mm256_castpd_si256(t),
            );
            (
                _mm256_castsi256_pd(_mm256_add_epi64(z0, t)),
                _mm256_castsi256_pd(_mm256_add_epi64(_mm256_sub_epi64(z0, t), self.four_p)),
            )
        } else {
            (_mm256_add_pd(z0, t), _mm256_sub_pd(z0, t))
        }
    }

    /// Gentleman–Sande butterfly on the inverse's lazy values.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn inv_bf(&self, z0: __m256d, z1: __m256d, w: &Twiddle) -> (__m256d, __m256d) {
        let (s, d) = self.sum_diff(z0, z1);
        let s = if WIDE {
            _mm256_castsi256_pd(cond_sub(_mm256_castpd_si256(s), self.four_p))
        } else {
            self.reduce(s)
        };
        (s, self.mul(d, w))
    }

    /// z0 + z1 and z0 − z1 (+ 4p for Shoup, to stay unsigned).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn sum_diff(&self, z0: __m256d, z1: __m256d) -> (__m256d, __m256d) {
        if WIDE {
            let (a, b) = (_mm256_castpd_si256(z0), _mm256_castpd_si256(z1));
            (
                _mm256_castsi256_pd(_mm256_add_epi64(a, b)),
                _mm256_castsi256_pd(_mm256_add_epi64(_mm256_sub_epi64(a, b), self.four_p)),
            )
        } else {
            (_mm256_add_pd(z0, z1), _mm256_sub_pd(z0, z1))
        }
    }

    /// The inverse's last butterfly: ((z0 + z1)·n⁻¹, (z0 − z1)·w), as
    /// canonical u64.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn inv_last(&self, z0: __m256d, z1: __m256d, ni: &Twiddle, w: &Twiddle) -> (__m256d, __m256d) {
        let (s, d) = self.sum_diff(z0, z1);
        let (y0, y1) = (self.mul(s, ni), self.mul(d, w));
        if WIDE {
            let canon = |y: __m256d| {
                let y = cond_sub(_mm256_castpd_si256(y), self.two_p);
                _mm256_castsi256_pd(cond_sub(y, self.p_i))
            };
            (canon(y0), canon(y1))
        } else {
            (
                self.to_u64(self.positive(y0)),
                self.to_u64(self.positive(y1)),
            )
        }
    }

    /// A forward value's canonical residue, as u64.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn fwd_output(&self, z: __m256d) -> __m256d {
        if WIDE {
            let z = cond_sub(_mm256_castpd_si256(z), self.four_p);
            let z = cond_sub(z, self.two_p);
            _mm256_castsi256_pd(cond_sub(z, self.p_i))
        } else {
            self.to_u64(self.positive(self.reduce(z)))
        }
    }

    /// The inverse's input value for a canonical word.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn inv_input(&self, x: __m256i) -> __m256d {
        if WIDE {
            _mm256_castsi256_pd(x)
        } else {
            self.to_f64(x)
        }
    }

    /// The forward's first-pass value for the source word(s) x.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn input(&self, x: __m256i, lift: Lift) -> __m256d {
        let big = |half: u64| _mm256_cmpgt_epi64(x, splat_u64(half));
        match lift {
            Lift::None => self.inv_input(x),
            Lift::Center { half, q } if WIDE => {
                // x + p − q (wrapping) where x > q/2: in [0, p).
                let shift = _mm256_and_si256(big(half), splat_u64(self.p_value().wrapping_sub(q)));
                _mm256_castsi256_pd(_mm256_add_epi64(x, shift))
            }
            Lift::Center { half, q } => {
                let big = _mm256_castsi256_pd(big(half));
                _mm256_sub_pd(self.to_f64(x), _mm256_and_pd(big, splat(q as f64)))
            }
            Lift::Fold { half, qp } => {
                let big = _mm256_castsi256_pd(big(half));
                let x_h = self.to_f64(_mm256_srli_epi64::<32>(x));
                let x_l = self.to_f64(_mm256_and_si256(x, splat_u64(0xffff_ffff)));
                let two32 = Twiddle {
                    w: _mm256_castpd_si256(self.two32),
                    w_h: _mm256_setzero_si256(),
                    wq: _mm256_setzero_si256(),
                    wq_h: _mm256_setzero_si256(),
                };
                let v = _mm256_add_pd(self.mul(x_h, &two32), x_l);
                _mm256_sub_pd(v, _mm256_and_pd(big, splat(qp as f64)))
            }
        }
    }

    /// p as a word (lane 0 of the broadcast).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn p_value(&self) -> u64 {
        _mm256_extract_epi64::<0>(self.p_i) as u64
    }
}

/// 2^52: x < 2^52 ORed into its mantissa is the double 2^52 + x.
const MAGIC: f64 = 4_503_599_627_370_496.0;

/// The integer nearest to x (ties to even).
#[inline]
#[target_feature(enable = "avx2,fma")]
fn round(x: __m256d) -> __m256d {
    _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(x)
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn splat(x: f64) -> __m256d {
    _mm256_set1_pd(x)
}

/// The words [w_k, w_k, w_k+1, w_k+1].
#[inline]
#[target_feature(enable = "avx2,fma")]
fn pair(w: &[u64], k: usize) -> __m256i {
    assert!(k + 2 <= w.len());
    // SAFETY: the assert keeps the two words read inside `w`.
    let v = unsafe { _mm_loadu_si128(w.as_ptr().add(k).cast()) };
    _mm256_permute4x64_epi64::<0b0101_0000>(_mm256_castsi128_si256(v))
}

/// Four words of `s` holding the transform's working values.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn load_f(s: &[u64], i: usize) -> __m256d {
    _mm256_castsi256_pd(load_u64(s, i))
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn store_f(s: &mut [u64], i: usize, v: __m256d) {
    store_u64(s, i, _mm256_castpd_si256(v))
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn load_u64(s: &[u64], i: usize) -> __m256i {
    assert!(i + 4 <= s.len());
    // SAFETY: the assert keeps the 4 lanes read inside `s`; unaligned load.
    unsafe { _mm256_loadu_si256(s.as_ptr().add(i).cast()) }
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn store_u64(s: &mut [u64], i: usize, v: __m256i) {
    assert!(i + 4 <= s.len());
    // SAFETY: the assert keeps the 4 lanes written inside `s`; unaligned store.
    unsafe { _mm256_storeu_si256(s.as_mut_ptr().add(i).cast(), v) }
}
