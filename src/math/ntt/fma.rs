//! An AVX2 negacyclic NTT for primes below 2^45 on FP64 fused multiply-adds
//! (the `avx2` class; AVX2 has no 64-bit integer multiply, and its 32×32
//! partial products cost three to four multiplies per 64-bit one, while the
//! FMA units take two double products per cycle).
//!
//! Values are held as doubles that are exact integers, *signed* and lazily
//! reduced: congruent to the true residue modulo p, with magnitude below a
//! tracked bound. The modular product of z (|z| ≤ M < 2^49) and a canonical
//! twiddle w < p < 2^45:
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
//! Outputs are made canonical (a reduction, then + p where negative), so
//! they equal tfhe-ntt's bit for bit.
//!
//! Schedule: the layers wider than an L1 block (16 KiB) run as passes over
//! the whole polynomial, two layers per pass (radix 4); then each block runs
//! its remaining layers in L1, the last two (partners in the same vector)
//! regrouped by 128-bit and 64-bit lane shuffles. The forward's first pass
//! converts (or lifts) the u64 input, its last converts back; the inverse
//! mirrors that.

use crate::math::modular::Modulus;
use core::arch::x86_64::*;

/// Elements per cache block (16 KiB) for the inner layers.
const BLOCK: usize = 2048;

/// Largest prime the kernel takes.
pub(super) const MAX_MODULUS: u64 = 1 << 45;

/// Bound on every intermediate magnitude (see the module doc).
const MAX_VALUE: f64 = (1u64 << 49) as f64;

/// Twiddles ψ^(±bitrev(k)) as doubles, per direction.
pub(super) struct Fma {
    n: usize,
    p: u64,
    fwd_w: Vec<f64>,
    /// Entry 1 (the last layer's twiddle) includes the factor n⁻¹.
    inv_w: Vec<f64>,
    n_inv: f64,
    /// 2^32 mod p, for the folded lift of a wide source.
    two32: f64,
}

/// How the forward's first pass reads a single-prime source x < q.
#[derive(Clone, Copy)]
enum Lift {
    /// The input is already a residue modulo p.
    None,
    /// q/2 < p: the centered residue x − q·[x > q/2] itself (|·| ≤ q/2 < p).
    Center { half: u64, q: f64 },
    /// q < 2^62 with q > 2p: x_h·(2^32 mod p) + x_l − (q mod p)·[x > q/2],
    /// below 0.7p + 2^32 + p < 3p (p > 2^32).
    Fold { half: u64, qp: f64 },
}

/// Whether the kernel's bounds hold for size n and prime p: n ≥ 16 a power
/// of two, p < [`MAX_MODULUS`] and (log2 n + 3)·p < 2^49.
pub(super) fn takes(n: usize, p: u64) -> bool {
    n >= 16
        && n.is_power_of_two()
        && p < MAX_MODULUS
        && ((n.trailing_zeros() + 3) as f64) * (p as f64) < MAX_VALUE
}

/// AVX2 + FMA in force (the `avx2` class, not a wider one).
pub(super) fn kernel_available() -> bool {
    crate::math::simd::SimdClass::active() == crate::math::simd::SimdClass::Avx2
}

impl Fma {
    /// Tables for size n ≥ 16 modulo p < [`MAX_MODULUS`] with primitive
    /// 2n-th root ψ; `None` when the kernel cannot run (size, modulus,
    /// bound, or class).
    pub(super) fn new(n: usize, m: &Modulus, psi: u64) -> Option<Self> {
        let p = m.value();
        let bits = n.trailing_zeros();
        if !takes(n, p) || !kernel_available() {
            return None;
        }
        let psi_inv = m.inv(psi)?;
        let n_inv = m.inv(n as u64)?;
        let table = |root: u64| -> Vec<u64> {
            let pows: Vec<u64> = std::iter::successors(Some(1), |&x| Some(m.mul(x, root)))
                .take(n)
                .collect();
            (0..n).map(|k| pows[super::bitrev(k, bits)]).collect()
        };
        let mut inv_w = table(psi_inv);
        inv_w[1] = m.mul(inv_w[1], n_inv);
        Some(Fma {
            n,
            p,
            fwd_w: table(psi).into_iter().map(|w| w as f64).collect(),
            inv_w: inv_w.into_iter().map(|w| w as f64).collect(),
            n_inv: n_inv as f64,
            two32: m.reduce(1 << 32) as f64,
        })
    }

    /// Coefficients (< p) → evaluations in bit-reversed order, canonical.
    pub(super) fn fwd(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        // SAFETY: `new` checked that the AVX2 class (AVX2 + FMA) is in force.
        unsafe { self.fwd_avx2(a, None, Lift::None) }
    }

    /// How the first pass lifts residues modulo q, if it can.
    fn lift_from(&self, q: u64) -> Option<Lift> {
        let p = self.p;
        if q / 2 < p {
            Some(Lift::Center {
                half: q / 2,
                q: q as f64,
            })
        } else if q < 1 << 62 && p > 1 << 32 {
            Some(Lift::Fold {
                half: q / 2,
                qp: (q % p) as f64,
            })
        } else {
            None
        }
    }

    /// Whether [`Fma::fwd_lifted`] takes residues modulo q.
    pub(super) fn lifts(&self, q: u64) -> bool {
        self.lift_from(q).is_some()
    }

    /// out ← fwd(lift(x)) for residues x < q ([`Fma::lifts`]), lift the
    /// centered residue brought to p, inside the first pass.
    pub(super) fn fwd_lifted(&self, out: &mut [u64], x: &[u64], q: u64) {
        let lift = self.lift_from(q).expect("fwd_lifted needs `lifts(q)`");
        assert!(out.len() == self.n && x.len() == self.n);
        // SAFETY: as in `fwd`.
        unsafe { self.fwd_avx2(out, Some(x), lift) }
    }

    /// Evaluations (< p, bit-reversed) → coefficients divided by n, canonical.
    pub(super) fn inv(&self, a: &mut [u64]) {
        assert_eq!(a.len(), self.n);
        // SAFETY: as in `fwd`.
        unsafe { self.inv_avx2(a, None) }
    }

    /// out ← inv(src), reading src only in the first pass.
    pub(super) fn inv_into(&self, out: &mut [u64], src: &[u64]) {
        assert!(out.len() == self.n && src.len() == self.n);
        // SAFETY: as in `fwd`.
        unsafe { self.inv_avx2(out, Some(src)) }
    }

    #[target_feature(enable = "avx2,fma")]
    fn fwd_avx2(&self, a: &mut [u64], src: Option<&[u64]>, lift: Lift) {
        let (n, c) = (self.n, Arith::new(self.p, self.two32));
        let blk = BLOCK.min(n);
        let load_in = |s: &[u64], i: usize| c.lift(load_u64(s, i), lift);
        let mut t = n / 2;
        let mut first = true;
        // Outer layers (groups wider than a block), two per pass.
        while t >= blk {
            let from = if first { src.unwrap_or(&[]) } else { &[] };
            let read = |a: &[u64], i: usize| {
                if first {
                    load_in(if src.is_some() { from } else { a }, i)
                } else {
                    load_f(a, i)
                }
            };
            if t / 2 >= blk {
                for g in (0..n).step_by(2 * t) {
                    let k = (n + g) / (2 * t);
                    let w0 = splat(self.fwd_w[k]);
                    let (w1, w2) = (splat(self.fwd_w[2 * k]), splat(self.fwd_w[2 * k + 1]));
                    let h = t / 2;
                    for j in (g..g + h).step_by(4) {
                        let (v0, v1, v2, v3) = (
                            read(a, j),
                            read(a, j + h),
                            read(a, j + t),
                            read(a, j + t + h),
                        );
                        let (v0, v2) = c.fwd_bf(v0, v2, w0);
                        let (v1, v3) = c.fwd_bf(v1, v3, w0);
                        let (v0, v1) = c.fwd_bf(v0, v1, w1);
                        let (v2, v3) = c.fwd_bf(v2, v3, w2);
                        store_f(a, j, v0);
                        store_f(a, j + h, v1);
                        store_f(a, j + t, v2);
                        store_f(a, j + t + h, v3);
                    }
                }
                t /= 4;
            } else {
                for g in (0..n).step_by(2 * t) {
                    let w = splat(self.fwd_w[(n + g) / (2 * t)]);
                    for j in (g..g + t).step_by(4) {
                        let (x, y) = c.fwd_bf(read(a, j), read(a, j + t), w);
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
                    let w = splat(self.fwd_w[(n + off) / (2 * t) + i]);
                    let base = i * 2 * t;
                    let (lo, hi) = group.split_at_mut(t);
                    for j in (0..t).step_by(4) {
                        let (x, y) = if first {
                            match src_block {
                                Some(s) => (load_in(s, base + j), load_in(s, base + t + j)),
                                None => (load_in(lo, j), load_in(hi, j)),
                            }
                        } else {
                            (load_f(lo, j), load_f(hi, j))
                        };
                        let (x, y) = c.fwd_bf(x, y, w);
                        store_f(lo, j, x);
                        store_f(hi, j, y);
                    }
                }
                t /= 2;
                if first {
                    first = false;
                }
            }
            // The last two layers (t = 2, 1), eight values at a time.
            let w2 = &self.fwd_w[(n + off) / 4..];
            let w1 = &self.fwd_w[(n + off) / 2..];
            for s in (0..blk).step_by(8) {
                let (va, vb) = (load_f(block, s), load_f(block, s + 4));
                // t = 2: [a0 a1 b0 b1] against [a2 a3 b2 b3].
                let x = _mm256_permute2f128_pd::<0x20>(va, vb);
                let y = _mm256_permute2f128_pd::<0x31>(va, vb);
                let (x, y) = c.fwd_bf(x, y, pair(w2, s / 4));
                // t = 1: [c0 c2 c4 c6] against [c1 c3 c5 c7].
                let u = _mm256_unpacklo_pd(x, y);
                let v = _mm256_unpackhi_pd(x, y);
                let (u, v) = c.fwd_bf(u, v, load_f64(w1, s / 2));
                let (u, v) = (c.canonical(u), c.canonical(v));
                let lo = _mm256_unpacklo_pd(u, v);
                let hi = _mm256_unpackhi_pd(u, v);
                store_u64(block, s, c.to_u64(_mm256_permute2f128_pd::<0x20>(lo, hi)));
                store_u64(
                    block,
                    s + 4,
                    c.to_u64(_mm256_permute2f128_pd::<0x31>(lo, hi)),
                );
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn inv_avx2(&self, a: &mut [u64], src: Option<&[u64]>) {
        let (n, c) = (self.n, Arith::new(self.p, self.two32));
        let blk = BLOCK.min(n);
        let ni = splat(self.n_inv);
        // The last layer (t = n/2) scales by n⁻¹ and writes canonical u64.
        let last = |a: &mut [u64], lo: usize, hi: usize, t_w: __m256d| {
            let (z0, z1) = (load_f(a, lo), load_f(a, hi));
            let y0 = c.mul(_mm256_add_pd(z0, z1), ni);
            let y1 = c.mul(_mm256_sub_pd(z0, z1), t_w);
            store_u64(a, lo, c.to_u64(c.positive(y0)));
            store_u64(a, hi, c.to_u64(c.positive(y1)));
        };
        let w_last = splat(self.inv_w[1]);
        for (b, block) in a.chunks_exact_mut(blk).enumerate() {
            let off = b * blk;
            let w1 = &self.inv_w[(n + off) / 2..];
            let w2 = &self.inv_w[(n + off) / 4..];
            for s in (0..blk).step_by(8) {
                let from: &[u64] = match src {
                    Some(x) => &x[off..off + blk],
                    None => block,
                };
                let (va, vb) = (c.to_f64(load_u64(from, s)), c.to_f64(load_u64(from, s + 4)));
                // t = 1: [c0 c2 c4 c6] against [c1 c3 c5 c7].
                let lo = _mm256_permute2f128_pd::<0x20>(va, vb);
                let hi = _mm256_permute2f128_pd::<0x31>(va, vb);
                let u = _mm256_unpacklo_pd(lo, hi);
                let v = _mm256_unpackhi_pd(lo, hi);
                let (u, v) = c.inv_bf(u, v, load_f64(w1, s / 2));
                // t = 2: [d0 d1 d4 d5] against [d2 d3 d6 d7].
                let x = _mm256_unpacklo_pd(u, v);
                let y = _mm256_unpackhi_pd(u, v);
                let (x, y) = c.inv_bf(x, y, pair(w2, s / 4));
                store_f(block, s, _mm256_permute2f128_pd::<0x20>(x, y));
                store_f(block, s + 4, _mm256_permute2f128_pd::<0x31>(x, y));
            }
            let mut t = 4;
            while t < blk {
                let is_last = 2 * t == n;
                for (i, group) in block.chunks_exact_mut(2 * t).enumerate() {
                    let w = splat(self.inv_w[(n + off) / (2 * t) + i]);
                    let (lo, hi) = group.split_at_mut(t);
                    for j in (0..t).step_by(4) {
                        if is_last {
                            let (z0, z1) = (load_f(lo, j), load_f(hi, j));
                            let y0 = c.mul(_mm256_add_pd(z0, z1), ni);
                            let y1 = c.mul(_mm256_sub_pd(z0, z1), w);
                            store_u64(lo, j, c.to_u64(c.positive(y0)));
                            store_u64(hi, j, c.to_u64(c.positive(y1)));
                        } else {
                            let (x, y) = c.inv_bf(load_f(lo, j), load_f(hi, j), w);
                            store_f(lo, j, x);
                            store_f(hi, j, y);
                        }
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
                    let (w1, w2) = (splat(self.inv_w[k]), splat(self.inv_w[k + 1]));
                    let w0 = splat(self.inv_w[k / 2]);
                    for j in (g..g + t).step_by(4) {
                        let (v0, v1) = (load_f(a, j), load_f(a, j + t));
                        let (v2, v3) = (load_f(a, j + 2 * t), load_f(a, j + 3 * t));
                        let (v0, v1) = c.inv_bf(v0, v1, w1);
                        let (v2, v3) = c.inv_bf(v2, v3, w2);
                        let (v0, v2) = c.inv_bf(v0, v2, w0);
                        let (v1, v3) = c.inv_bf(v1, v3, w0);
                        store_f(a, j, v0);
                        store_f(a, j + t, v1);
                        store_f(a, j + 2 * t, v2);
                        store_f(a, j + 3 * t, v3);
                    }
                }
                t *= 4;
            } else if 4 * t == n {
                // Layers t and 2t = n/2, the last.
                let (w1, w2) = (splat(self.inv_w[2]), splat(self.inv_w[3]));
                for j in (0..t).step_by(4) {
                    let (v0, v1) = (load_f(a, j), load_f(a, j + t));
                    let (v2, v3) = (load_f(a, j + 2 * t), load_f(a, j + 3 * t));
                    let (v0, v1) = c.inv_bf(v0, v1, w1);
                    let (v2, v3) = c.inv_bf(v2, v3, w2);
                    store_f(a, j, v0);
                    store_f(a, j + t, v1);
                    store_f(a, j + 2 * t, v2);
                    store_f(a, j + 3 * t, v3);
                    last(a, j, j + 2 * t, w_last);
                    last(a, j + t, j + 3 * t, w_last);
                }
                t *= 4;
            } else {
                for j in (0..t).step_by(4) {
                    last(a, j, j + t, w_last);
                }
                t *= 2;
            }
        }
    }
}

/// The butterflies' arithmetic modulo p on signed integer doubles.
struct Arith {
    p: __m256d,
    p_inv: __m256d,
    two32: __m256d,
}

impl Arith {
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn new(p: u64, two32: f64) -> Self {
        Arith {
            p: splat(p as f64),
            p_inv: splat(1.0 / p as f64),
            two32: splat(two32),
        }
    }

    /// z·w mod p in (−0.7p, 0.7p), for |z| < 2^49 and canonical w.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn mul(&self, z: __m256d, w: __m256d) -> __m256d {
        let h = _mm256_mul_pd(z, w);
        let l = _mm256_fmsub_pd(z, w, h);
        let q = round(_mm256_mul_pd(h, self.p_inv));
        _mm256_add_pd(_mm256_fnmadd_pd(q, self.p, h), l)
    }

    /// z mod p in [−p/2 − 1, p/2 + 1], for |z| < 2^49.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn reduce(&self, z: __m256d) -> __m256d {
        _mm256_fnmadd_pd(round(_mm256_mul_pd(z, self.p_inv)), self.p, z)
    }

    /// z + p where z < 0 (for −p < z < p): canonical.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn positive(&self, z: __m256d) -> __m256d {
        let neg = _mm256_cmp_pd::<_CMP_LT_OQ>(z, _mm256_setzero_pd());
        _mm256_add_pd(z, _mm256_and_pd(neg, self.p))
    }

    /// A lazy value's canonical residue.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn canonical(&self, z: __m256d) -> __m256d {
        self.positive(self.reduce(z))
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn fwd_bf(&self, z0: __m256d, z1: __m256d, w: __m256d) -> (__m256d, __m256d) {
        let t = self.mul(z1, w);
        (_mm256_add_pd(z0, t), _mm256_sub_pd(z0, t))
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn inv_bf(&self, z0: __m256d, z1: __m256d, w: __m256d) -> (__m256d, __m256d) {
        let s = self.reduce(_mm256_add_pd(z0, z1));
        (s, self.mul(_mm256_sub_pd(z0, z1), w))
    }

    /// x < 2^52 as a double, exactly.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn to_f64(&self, x: __m256i) -> __m256d {
        let magic = splat(MAGIC);
        _mm256_sub_pd(
            _mm256_castsi256_pd(_mm256_or_si256(x, _mm256_castpd_si256(magic))),
            magic,
        )
    }

    /// A canonical double (an integer in [0, 2^52)) as u64.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn to_u64(&self, z: __m256d) -> __m256i {
        let magic = splat(MAGIC);
        _mm256_xor_si256(
            _mm256_castpd_si256(_mm256_add_pd(z, magic)),
            _mm256_castpd_si256(magic),
        )
    }

    /// The first pass's input value for the source word(s) x.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn lift(&self, x: __m256i, lift: Lift) -> __m256d {
        match lift {
            Lift::None => self.to_f64(x),
            Lift::Center { half, q } => {
                let big =
                    _mm256_castsi256_pd(_mm256_cmpgt_epi64(x, _mm256_set1_epi64x(half as i64)));
                _mm256_sub_pd(self.to_f64(x), _mm256_and_pd(big, splat(q)))
            }
            Lift::Fold { half, qp } => {
                let big =
                    _mm256_castsi256_pd(_mm256_cmpgt_epi64(x, _mm256_set1_epi64x(half as i64)));
                let x_h = self.to_f64(_mm256_srli_epi64::<32>(x));
                let x_l = self.to_f64(_mm256_and_si256(x, _mm256_set1_epi64x(0xffff_ffff)));
                let v = _mm256_add_pd(self.mul(x_h, self.two32), x_l);
                _mm256_sub_pd(v, _mm256_and_pd(big, splat(qp)))
            }
        }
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

/// The twiddles [w_k, w_k, w_k+1, w_k+1].
#[inline]
#[target_feature(enable = "avx2,fma")]
fn pair(w: &[f64], k: usize) -> __m256d {
    assert!(k + 2 <= w.len());
    // SAFETY: the assert keeps the two doubles read inside `w`.
    let v = unsafe { _mm_loadu_pd(w.as_ptr().add(k)) };
    _mm256_permute4x64_pd::<0b0101_0000>(_mm256_castpd128_pd256(v))
}

#[inline]
#[target_feature(enable = "avx2,fma")]
fn load_f64(s: &[f64], i: usize) -> __m256d {
    assert!(i + 4 <= s.len());
    // SAFETY: the assert keeps the 4 lanes read inside `s`.
    unsafe { _mm256_loadu_pd(s.as_ptr().add(i)) }
}

/// Four words of `s` holding doubles (the transform's working form).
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
