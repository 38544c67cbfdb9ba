//! The hot modular loops of key switching and basis conversion, each as a
//! portable scalar kernel (the reference, and the fallback) plus vector
//! versions picked at run time by the class in force ([`class`]: the best
//! the CPU has, or `FLATCRYPT_SIMD`, or a test's scope).
//!
//! Every kernel computes exactly the same integers on both paths; the tests
//! below check that on random and edge inputs. Slices are limb-major where a
//! kernel reads several limbs (`y[i·n + c]` = coefficient c of limb i).

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
pub mod class;
#[cfg(target_arch = "x86_64")]
mod ifma;
#[cfg(test)]
mod tests;

#[cfg(target_arch = "x86_64")]
pub(crate) use ifma::FoldedLift;

use super::modular::{Modulus, ShoupConst};
use super::scratch::Scratch;
pub use class::SimdClass;

/// Most terms [`dot_sub`] sums (the basis converter's source-size limit).
pub(crate) const MAX_DOT_TERMS: usize = 15;

/// Whether the AVX-512 kernels may run (F and DQ): the class in force
/// ([`class::active`]) is AVX-512, which only a CPU with it can be in.
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx512_available() -> bool {
    class::active() >= SimdClass::Avx512
}

/// Whether the AVX2 kernels may run (the class in force is AVX2 or wider).
#[cfg(target_arch = "x86_64")]
pub(crate) fn avx2_available() -> bool {
    class::active() >= SimdClass::Avx2
}

/// Whether the class in force is exactly AVX2 (the AVX2 kernels run where
/// no AVX-512 one does).
#[cfg(target_arch = "x86_64")]
fn avx2_only() -> bool {
    class::active() == SimdClass::Avx2
}

/// Whether the IFMA (52-bit multiply-add) kernels may run.
#[cfg(target_arch = "x86_64")]
pub(crate) fn ifma_available() -> bool {
    use std::sync::OnceLock;
    static DETECTED: OnceLock<bool> = OnceLock::new();
    avx512_available() && *DETECTED.get_or_init(|| std::is_x86_feature_detected!("avx512ifma"))
}

/// Runs the AVX-512 kernel `$f` when available (returning how many leading
/// coefficients it handled), else 0.
macro_rules! vector_prefix {
    ($f:ident $(::<$g:ident>)? ($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        let done = if avx512_available() {
            // SAFETY: the kernel only needs AVX-512 F/DQ, detected just above.
            unsafe { avx512::$f $(::<$g>)? ($($arg),*) }
        } else {
            0
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0usize;
        done
    }};
}

/// Runs the IFMA kernel `$fi` when `$ok` holds and the CPU has IFMA, else
/// the AVX-512 kernel `$f` when available; evaluates to how many leading
/// coefficients were handled.
macro_rules! ifma_or_vector_prefix {
    ($ok:expr, $fi:ident, $f:ident $(::<$g:ident>)? ($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        let done = if $ok && ifma_available() {
            // SAFETY: the kernel needs AVX-512 F/DQ/IFMA, detected just above.
            unsafe { ifma::$fi $(::<$g>)? ($($arg),*) }
        } else {
            vector_prefix!($f $(::<$g>)? ($($arg),*))
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = {
            let _ = $ok;
            0usize
        };
        done
    }};
}

/// Runs the AVX2 kernel `$f` when the class in force is AVX2 and `$ok`
/// holds, else evaluates `$other`; either way, how many leading
/// coefficients were handled.
macro_rules! avx2_or {
    ($ok:expr, $f:ident $(::<$g:ident>)? ($($arg:expr),*), $other:expr) => {{
        #[cfg(target_arch = "x86_64")]
        let done = if avx2_only() && $ok {
            // SAFETY: the kernel needs AVX2 and FMA, in the class just checked.
            unsafe { avx2::$f $(::<$g>)? ($($arg),*) }
        } else {
            $other
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = $other;
        done
    }};
}

/// Below this bound a modulus takes the 52-bit IFMA paths.
const IFMA_MODULUS: u64 = 1 << 50;

/// x ← x·w mod p, for x < p.
pub(crate) fn mul_shoup_assign(x: &mut [u64], m: &Modulus, w: ShoupConst) {
    let ok = m.value() < IFMA_MODULUS;
    let done = avx2_or!(
        m.value() < avx2::SHOUP_MODULUS,
        mul_shoup_assign(x, m, w),
        ifma_or_vector_prefix!(ok, mul_shoup_assign_ifma, mul_shoup_assign(x, m, w))
    );
    scalar::mul_shoup_assign(&mut x[done..], m, w);
}

/// acc ← acc + y·w mod p, for acc, y < p (common length).
pub(crate) fn add_mul_shoup_assign(acc: &mut [u64], y: &[u64], m: &Modulus, w: ShoupConst) {
    let ok = m.value() < IFMA_MODULUS;
    let done = avx2_or!(
        m.value() < avx2::SHOUP_MODULUS,
        add_mul_shoup_assign(acc, y, m, w),
        ifma_or_vector_prefix!(
            ok,
            add_mul_shoup_assign_ifma,
            add_mul_shoup_assign(acc, y, m, w)
        )
    );
    scalar::add_mul_shoup_assign(&mut acc[done..], &y[done.min(y.len())..], m, w);
}

/// x ← (x + d)·w mod p if `ADD`, else (x − d)·w mod p; x, d < p.
pub(crate) fn combine_mul_shoup_assign<const ADD: bool>(
    x: &mut [u64],
    d: &[u64],
    m: &Modulus,
    w: ShoupConst,
) {
    let ok = m.value() < IFMA_MODULUS;
    let done = avx2_or!(
        m.value() < avx2::SHOUP_MODULUS,
        combine_mul_shoup_assign::<ADD>(x, d, m, w),
        ifma_or_vector_prefix!(
            ok,
            combine_mul_shoup_assign_ifma,
            combine_mul_shoup_assign::<ADD>(x, d, m, w)
        )
    );
    scalar::combine_mul_shoup_assign::<ADD>(&mut x[done..], &d[done.min(d.len())..], m, w);
}

/// A rotation's last steps in one pass: y = (x − d)·w + c mod p (c
/// optional; x, d, c < p), then out[d_s + l] = y[8s + L_s[l]] for each
/// source block s = (d_s, L_s) of an automorphism.
#[allow(clippy::too_many_arguments)] // one fused pass over four slices
pub(crate) fn combine_mul_shoup_permuted(
    out: &mut [u64],
    x: &[u64],
    d: &[u64],
    c: Option<&[u64]>,
    m: &Modulus,
    w: ShoupConst,
    blocks: &[(u32, [u8; 8])],
) {
    let ok = m.value() < IFMA_MODULUS;
    let done = avx2_or!(
        m.value() < avx2::SHOUP_MODULUS,
        combine_mul_shoup_permuted(out, x, d, c, m, w, blocks),
        ifma_or_vector_prefix!(
            ok,
            combine_mul_shoup_permuted_ifma,
            combine_mul_shoup_permuted(out, x, d, c, m, w, blocks)
        )
    );
    scalar::combine_mul_shoup_permuted(out, x, d, c, m, w, blocks, done);
}

/// out ← (x − q·[x > q/2]) mod b for x < q: the centered residue of x
/// modulo q, brought to modulus b.
pub(crate) fn lift_centered(out: &mut [u64], x: &[u64], q: u64, b: &Modulus) {
    // The IFMA split pays off only where a Shoup reduction is needed (q > 2b).
    let ok = b.value() < IFMA_MODULUS && q > 2 * b.value() && q < 1 << 62;
    let done = avx2_or!(
        b.value() < avx2::SHOUP_MODULUS && q < 1 << 62,
        lift_centered(out, x, q, b),
        ifma_or_vector_prefix!(ok, lift_centered_ifma, lift_centered(out, x, q, b))
    );
    scalar::lift_centered(&mut out[done..], &x[done.min(x.len())..], q, b);
}

/// Lemire's exact map on 48-bit candidates (byte-packed, 6 bytes each, for
/// p < 2^42): as many of the first `candidates` as the vector kernel takes,
/// kept residues appended to `out` in order. `bytes` must extend 16 bytes
/// past the candidates. Returns (candidates consumed, residues written); the
/// caller maps the rest.
pub(crate) fn lemire48(
    bytes: &[u8],
    candidates: usize,
    p: u64,
    threshold: u64,
    out: &mut [u64],
) -> (usize, usize) {
    #[cfg(target_arch = "x86_64")]
    if p < 1 << 42 && ifma_available() && vbmi_available() {
        // SAFETY: the kernel needs AVX-512 F/DQ/IFMA/BW/VBMI, detected here.
        return unsafe { ifma::lemire48_ifma(bytes, candidates, p, threshold, out) };
    }
    let _ = (bytes, candidates, p, threshold, out);
    (0, 0)
}

/// Whether the byte-permute (VBMI) kernels may run (within AVX-512).
#[cfg(target_arch = "x86_64")]
fn vbmi_available() -> bool {
    use std::sync::OnceLock;
    static DETECTED: OnceLock<bool> = OnceLock::new();
    avx512_available()
        && *DETECTED.get_or_init(|| {
            std::is_x86_feature_detected!("avx512bw") && std::is_x86_feature_detected!("avx512vbmi")
        })
}

/// The first pass of a fast basis conversion, for the k = `from.len()`
/// limbs of n coefficients in x (each below its modulus): y_i[c] ← x_i[c]·w[i]
/// mod q_i, and the overflow count v[c] ← round_ties_even(Σ_i y_i[c]·inv[i])
/// in f64. `from`, `w`, `inv`: k ≤ [`MAX_DOT_TERMS`] entries, y: k·n words.
pub(crate) fn scale_and_count(
    x: &[u64],
    n: usize,
    from: &[Modulus],
    w: &[ShoupConst],
    inv: &[f64],
    y: &mut [u64],
    v: &mut [u64],
) {
    #[cfg(target_arch = "x86_64")]
    if !from.is_empty() && avx2_only() && from.iter().all(|m| m.value() < avx2::SHOUP_MODULUS) {
        // SAFETY: the kernel needs AVX2 and FMA, in the class just checked.
        let done = unsafe { avx2::scale_and_count(x, n, from, w, inv, y, v) };
        return scalar::scale_and_count(x, n, from, w, inv, y, v, done);
    }
    let done = if from.is_empty() {
        0
    } else {
        ifma_or_vector_prefix!(
            true,
            scale_and_count_ifma,
            scale_and_count(x, n, from, w, inv, y, v)
        )
    };
    scalar::scale_and_count(x, n, from, w, inv, y, v, done);
}

/// out[c] ← Σ_i y_i[c]·w[i] − vq[v[c]] mod b, for the `w.len()` ≤
/// [`MAX_DOT_TERMS`] limbs of n coefficients in y (limb i below the
/// source modulus `from[i]`), v[c] < 16 and vq entries < b.
#[allow(clippy::too_many_arguments)] // the conversion's second pass, whole
pub(crate) fn dot_sub(
    out: &mut [u64],
    y: &[u64],
    n: usize,
    w: &[ShoupConst],
    vq: &[u64; 16],
    v: &[u64],
    b: &Modulus,
    from: &[Modulus],
) {
    #[cfg(target_arch = "x86_64")]
    let done = if ifma_available() {
        // SAFETY: the kernel needs AVX-512 F/DQ/IFMA, detected just above.
        unsafe { ifma::dot_sub_ifma(out, y, n, w, vq, v, b, from) }
    } else if avx2_only() && b.value() < avx2::SHOUP_MODULUS {
        // SAFETY: the kernel needs AVX2 and FMA, in the class just checked.
        unsafe { avx2::dot_sub(out, y, n, w, vq, v, b) }
    } else {
        vector_prefix!(dot_sub(out, y, n, w, vq, v, b))
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = {
        let _ = from;
        0usize
    };
    scalar::dot_sub(out, y, n, w, vq, v, b, done);
}

/// Whether [`dot_products`] runs a vector kernel for modulus m in the class
/// in force (callers may otherwise prefer tfhe-ntt's pointwise product).
pub(crate) fn dot_products_vectorized(m: &Modulus) -> bool {
    #[cfg(target_arch = "x86_64")]
    return ifma_available() || (avx2_only() && m.value() < avx2::DOT_MODULUS);
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = m;
        false
    }
}

/// Most terms one pass of [`dot_products`] accumulates before reducing (the
/// IFMA kernels are unrolled for each count up to it; 16 products of values
/// < 2^62 would still stay below 2^128).
const DOT_PRODUCT_CHUNK: usize = 8;

/// T inner products sharing the reads of `a` (T = 2 in key switching):
/// out_t ← Σ_j a_j·b_t[j] mod p, all inputs < p (common length; any
/// number of terms).
pub(crate) fn dot_products<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) {
    let mut out = out;
    let mut chunks = a.chunks(DOT_PRODUCT_CHUNK).enumerate();
    let Some((_, first)) = chunks.next() else {
        out.iter_mut().for_each(|o| o.fill(0));
        return;
    };
    let k = first.len();
    dot_products_chunk(
        out.each_mut().map(|o| &mut **o),
        first,
        b.map(|bt| &bt[..k]),
        m,
    );
    let mut tmp = [(); T].map(|_| Scratch::take(0));
    for (ci, chunk) in chunks {
        if ci == 1 {
            tmp = [(); T].map(|_| Scratch::take(out[0].len()));
        }
        let r = ci * DOT_PRODUCT_CHUNK..ci * DOT_PRODUCT_CHUNK + chunk.len();
        dot_products_chunk(
            tmp.each_mut().map(|t| &mut **t),
            chunk,
            b.map(|bt| &bt[r.clone()]),
            m,
        );
        for (o, t) in out.iter_mut().zip(&tmp) {
            o.iter_mut()
                .zip(t.iter())
                .for_each(|(x, &y)| *x = m.add(*x, y));
        }
    }
}

fn dot_products_chunk<const T: usize>(
    out: [&mut [u64]; T],
    a: &[&[u64]],
    b: [&[&[u64]]; T],
    m: &Modulus,
) {
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
    let mut out = out;
    #[cfg(target_arch = "x86_64")]
    let done = if m.value() < IFMA_MODULUS && ifma_available() {
        // SAFETY: the kernel needs AVX-512 F/DQ/IFMA, detected just above.
        unsafe { ifma::dot_products_ifma(out.each_mut().map(|o| &mut **o), a, b, m) }
    } else if ifma_available() {
        // SAFETY: as above.
        unsafe { ifma::dot_products_ifma_wide(out.each_mut().map(|o| &mut **o), a, b, m) }
    } else if avx512_available() {
        vector_prefix!(dot_products(out.each_mut().map(|o| &mut **o), a, b, m))
    } else if m.value() < avx2::DOT_MODULUS && a.len() <= DOT_PRODUCT_CHUNK && avx2_only() {
        // SAFETY: the kernel needs AVX2 and FMA, in the class just checked.
        unsafe { avx2::dot_products(out.each_mut().map(|o| &mut **o), a, b, m) }
    } else {
        0
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0usize;
    scalar::dot_products(out, a, b, m, done);
}

/// Blocks of eight: dst[d_s + l] ← src[8s + lanes_s[l]] for each source
/// block s = (d_s, lanes_s) (the block form of an NTT-domain automorphism).
/// Blocks in range.
pub(crate) fn permute_blocks(dst: &mut [u64], src: &[u64], blocks: &[(u32, [u8; 8])]) {
    let done = vector_prefix!(permute_blocks(dst, src, blocks));
    scalar::permute_blocks(dst, src, blocks, done);
}

/// The portable kernels: the reference for the vector ones and the fallback.
/// Multi-limb kernels take `start`, the first coefficient still to do.
pub(crate) mod scalar {
    use super::super::modular::{Modulus, ShoupConst};

    /// Exact u128 accumulation (≤ 16 terms), one Barrett reduction: the
    /// one-multiply [`ShortBarrett`] for p < 2^60 and up to eight terms
    /// (unrolled per term count), else the two-word [`Modulus::reduce_u128`].
    pub(crate) fn dot_products<const T: usize>(
        out: [&mut [u64]; T],
        a: &[&[u64]],
        b: [&[&[u64]]; T],
        m: &Modulus,
        start: usize,
    ) {
        if let Some(r) = ShortBarrett::new(m, a.len()) {
            macro_rules! by_terms {
                ($($k:literal)*) => {
                    match a.len() {
                        $($k => return dot_short::<T, $k>(out, a, b, &r, start),)*
                        _ => {}
                    }
                };
            }
            by_terms!(1 2 3 4 5 6 7 8);
        }
        for (o, bt) in out.into_iter().zip(b) {
            for (c, oc) in o.iter_mut().enumerate().skip(start) {
                let s = a
                    .iter()
                    .zip(bt)
                    .fold(0u128, |s, (x, y)| s + x[c] as u128 * y[c] as u128);
                *oc = m.reduce_u128(s);
            }
        }
    }

    /// Barrett reduction of a sum of at most eight products of residues
    /// modulo p < 2^60 with one 64×64-bit multiply for the quotient: for
    /// k = bit length of p and s < 8p² < 2^(2k+3), a = ⌊s/2^(k−1)⌋ <
    /// 2^(k+4) ≤ 2^64 and μ = ⌊2^(k+63)/p⌋ < 2^64 (p not a power of two),
    /// and q̂ = ⌊a·μ/2^64⌋ > s/p − s/2^(k+63) − 2^(k−1)/p − 1 > s/p − 3, so
    /// q̂ ∈ {q − 2, q − 1, q} for q = ⌊s/p⌋ and s − q̂·p < 3p < 2^62 needs
    /// two conditional subtractions.
    pub(crate) struct ShortBarrett {
        p: u64,
        mu: u64,
        /// k − 1, in 1..=59.
        shift: u32,
    }

    impl ShortBarrett {
        /// For sums of `terms` products modulo m; `None` if the bounds
        /// above do not hold (p ≥ 2^60, p a power of two, or more than
        /// eight terms).
        pub(crate) fn new(m: &Modulus, terms: usize) -> Option<Self> {
            let p = m.value();
            if p >= 1 << 60 || p.is_power_of_two() || terms > 8 {
                return None;
            }
            let k = u64::BITS - p.leading_zeros();
            Some(ShortBarrett {
                p,
                mu: ((1u128 << (k + 63)) / p as u128) as u64,
                shift: k - 1,
            })
        }

        /// s mod p, for s < 8p².
        #[inline(always)]
        pub(crate) fn reduce(&self, s: u128) -> u64 {
            let (lo, hi) = (s as u64, (s >> 64) as u64);
            // ⌊s/2^(k−1)⌋, one word since s < 2^(2k+3); 1 ≤ k − 1 ≤ 59.
            let a = (lo >> self.shift) | (hi << (64 - self.shift));
            let q = ((a as u128 * self.mu as u128) >> 64) as u64;
            let r = lo.wrapping_sub(q.wrapping_mul(self.p));
            let r = r.min(r.wrapping_sub(self.p));
            r.min(r.wrapping_sub(self.p))
        }
    }

    /// [`dot_products`] for K terms: operands cut to one common length
    /// first, so the unrolled loop indexes them without checks.
    fn dot_short<const T: usize, const K: usize>(
        out: [&mut [u64]; T],
        a: &[&[u64]],
        b: [&[&[u64]]; T],
        r: &ShortBarrett,
        start: usize,
    ) {
        let len = out.iter().map(|o| o.len()).min().unwrap_or(0);
        let len = a
            .iter()
            .chain(b.iter().flat_map(|bt| bt.iter()))
            .fold(len, |l, s| l.min(s.len()));
        let a: [&[u64]; K] = std::array::from_fn(|j| &a[j][..len]);
        let b: [[&[u64]; K]; T] = b.map(|bt| std::array::from_fn(|j| &bt[j][..len]));
        for (o, bt) in out.into_iter().zip(&b) {
            let o = &mut o[..len];
            for c in start..len {
                let s = a
                    .iter()
                    .zip(bt)
                    .fold(0u128, |s, (x, y)| s + x[c] as u128 * y[c] as u128);
                // Kept scalar: vectorized, the reductions lost to lane moves.
                o[c] = std::hint::black_box(r.reduce(s));
            }
        }
    }

    pub(crate) fn mul_shoup_assign(x: &mut [u64], m: &Modulus, w: ShoupConst) {
        x.iter_mut().for_each(|v| *v = m.mul_shoup(*v, w));
    }

    pub(crate) fn add_mul_shoup_assign(acc: &mut [u64], y: &[u64], m: &Modulus, w: ShoupConst) {
        acc.iter_mut()
            .zip(y)
            .for_each(|(a, &yv)| *a = m.add(*a, m.mul_shoup(yv, w)));
    }

    pub(crate) fn combine_mul_shoup_assign<const ADD: bool>(
        x: &mut [u64],
        d: &[u64],
        m: &Modulus,
        w: ShoupConst,
    ) {
        x.iter_mut().zip(d).for_each(|(a, &dv)| {
            let t = if ADD { m.add(*a, dv) } else { m.sub(*a, dv) };
            *a = m.mul_shoup(t, w);
        });
    }

    #[allow(clippy::too_many_arguments)] // mirrors the vector kernel
    pub(crate) fn combine_mul_shoup_permuted(
        out: &mut [u64],
        x: &[u64],
        d: &[u64],
        c: Option<&[u64]>,
        m: &Modulus,
        w: ShoupConst,
        blocks: &[(u32, [u8; 8])],
        start: usize,
    ) {
        for (s, (to, lanes)) in blocks.iter().enumerate().skip(start / 8) {
            for (l, &from) in lanes.iter().enumerate() {
                let i = 8 * s + from as usize;
                let y = m.mul_shoup(m.sub(x[i], d[i]), w);
                out[*to as usize + l] = c.map_or(y, |c| m.add(y, c[i]));
            }
        }
    }

    pub(crate) fn lift_centered(out: &mut [u64], x: &[u64], q: u64, b: &Modulus) {
        let (half, qb) = (q / 2, b.reduce(q));
        for (o, &xv) in out.iter_mut().zip(x) {
            *o = b.sub(b.reduce(xv), qb & ((xv > half) as u64).wrapping_neg());
        }
    }

    #[allow(clippy::too_many_arguments)] // mirrors the vector kernel
    pub(crate) fn scale_and_count(
        x: &[u64],
        n: usize,
        from: &[Modulus],
        w: &[ShoupConst],
        inv: &[f64],
        y: &mut [u64],
        v: &mut [u64],
        start: usize,
    ) {
        for (c, vc) in v.iter_mut().enumerate().take(n).skip(start) {
            let mut f = 0.0f64;
            for (i, ((m, &wi), &qi)) in from.iter().zip(w).zip(inv).enumerate() {
                let yc = m.mul_shoup(x[i * n + c], wi);
                y[i * n + c] = yc;
                f += yc as f64 * qi;
            }
            *vc = f.round_ties_even() as u64;
        }
    }

    #[allow(clippy::too_many_arguments)] // mirrors the vector kernel
    pub(crate) fn dot_sub(
        out: &mut [u64],
        y: &[u64],
        n: usize,
        w: &[ShoupConst],
        vq: &[u64; 16],
        v: &[u64],
        b: &Modulus,
        start: usize,
    ) {
        for (c, o) in out.iter_mut().enumerate().take(n).skip(start) {
            let acc = w
                .iter()
                .enumerate()
                .fold(0, |a, (i, &wi)| b.add(a, b.mul_shoup(y[i * n + c], wi)));
            *o = b.sub(acc, vq[v[c] as usize & 15]);
        }
    }

    pub(crate) fn permute_blocks(
        dst: &mut [u64],
        src: &[u64],
        blocks: &[(u32, [u8; 8])],
        start: usize,
    ) {
        for (s, (to, lanes)) in blocks.iter().enumerate().skip(start / 8) {
            for (l, &from) in lanes.iter().enumerate() {
                dst[*to as usize + l] = src[8 * s + from as usize];
            }
        }
    }
}
