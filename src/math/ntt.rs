//! Negacyclic NTTs over Z_p\[X\]/(X^n + 1).
//!
//! [`NttPlan`] wraps `tfhe_ntt::prime64::Plan` (n ≥ 16) and falls back to
//! the O(n²) [`reference_fwd`] for smaller n. Both use the same output order:
//! `fwd(a)[j] = a(ψ^(2·bitrev(j)+1))` for one primitive 2n-th root ψ, so
//! Galois automorphisms act on NTT vectors as fixed permutations.
//!
//! The transforms run on our own kernels where one applies: `harvey`
//! (AVX-512 IFMA, p < 2^61) and `avx2` (the `avx2` class, p < 2^60: FP64
//! FMA products below 2^45, Shoup products from 32×32-bit multiplies above). Their outputs equal tfhe-ntt's bit for bit; they lift a
//! single-prime source inside the first forward pass and read an
//! out-of-place inverse's source in its first pass. tfhe-ntt remains the
//! portable path and, in the tests, the kernels' oracle.

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod harvey;

use super::modular::Modulus;
use std::sync::Arc;

/// Reverses the low `bits` bits of `j`.
pub fn bitrev(j: usize, bits: u32) -> usize {
    if bits == 0 {
        0
    } else {
        j.reverse_bits() >> (usize::BITS - bits)
    }
}

/// The twiddle tables our kernels share: ψ^bitrev(k) and ψ⁻¹^bitrev(k)
/// for k < n (the powers in order, then permuted: n products, not n
/// exponentiations), n⁻¹ folded into the inverse table's entry 1 (the
/// inverse's last layer multiplies by it), and n⁻¹ itself; `None` if ψ or
/// n has no inverse modulo p.
pub(crate) fn bitrev_twiddles(
    n: usize,
    m: &Modulus,
    psi: u64,
) -> Option<(Vec<u64>, Vec<u64>, u64)> {
    let bits = n.trailing_zeros();
    let psi_inv = m.inv(psi)?;
    let n_inv = m.inv(n as u64)?;
    let table = |root: u64| -> Vec<u64> {
        let pows: Vec<u64> = std::iter::successors(Some(1), |&x| Some(m.mul(x, root)))
            .take(n)
            .collect();
        (0..n).map(|k| pows[bitrev(k, bits)]).collect()
    };
    let fwd = table(psi);
    let mut inv = table(psi_inv);
    inv[1] = m.mul(inv[1], n_inv);
    Some((fwd, inv, n_inv))
}

/// One of our kernels, if one applies to this prime in the class in force.
#[cfg(target_arch = "x86_64")]
enum Kernel {
    /// AVX-512 IFMA, p < 2^61.
    Harvey(Box<harvey::Harvey>),
    /// AVX2, p < 2^60.
    Avx2(Box<avx2::Avx2Ntt>),
}

/// Calls the same method on whichever kernel it is.
#[cfg(target_arch = "x86_64")]
macro_rules! on_kernel {
    ($k:expr, $f:ident($($arg:expr),*)) => {
        match $k {
            Kernel::Harvey(h) => h.$f($($arg),*),
            Kernel::Avx2(a) => a.$f($($arg),*),
        }
    };
}

#[cfg(target_arch = "x86_64")]
impl Kernel {
    /// Whether the kernel also runs the plain forward transform: not the
    /// AVX2 Shoup width, whose forward is no faster than tfhe-ntt's AVX2
    /// plan on the CPUs measured (docs/performance.md); its inverse and
    /// lifted forward are.
    fn plain_fwd(&self) -> bool {
        match self {
            Kernel::Harvey(_) => true,
            Kernel::Avx2(a) => !a.wide(),
        }
    }
}

#[cfg(target_arch = "x86_64")]
type Own = Option<Kernel>;
#[cfg(not(target_arch = "x86_64"))]
type Own = Option<std::convert::Infallible>;

enum Engine {
    /// tfhe-ntt (always kept: it also serves `mul_into`), and optionally our
    /// kernel that replaces its transforms.
    Fast(tfhe_ntt::prime64::Plan, Own),
    /// Powers ψ^0..ψ^(2n−1) for the O(n²) transform.
    Reference(Vec<u64>),
}

/// A negacyclic NTT of size n modulo one prime; cheap to clone (shared).
#[derive(Clone)]
pub struct NttPlan {
    n: usize,
    modulus: Modulus,
    psi: u64,
    engine: Arc<Engine>,
}

impl std::fmt::Debug for NttPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NttPlan(n={}, p={})", self.n, self.modulus.value())
    }
}

/// The smallest primitive 2n-th root of unity modulo p (p prime, p ≡ 1 mod 2n).
fn primitive_root_2n(m: &Modulus, n: usize) -> Option<u64> {
    let p = m.value();
    let two_n = 2 * n as u64;
    if !(p - 1).is_multiple_of(two_n) {
        return None;
    }
    (2..p.min(1 << 20))
        .map(|x| m.pow(x, (p - 1) / two_n))
        .find(|&r| m.pow(r, n as u64) == p - 1)
}

impl NttPlan {
    /// A plan for size n (a power of two ≥ 1) modulo the prime p ≡ 1 mod 2n;
    /// `None` otherwise.
    pub fn new(n: usize, p: u64) -> Option<Self> {
        let modulus = Modulus::new(p)?;
        if !n.is_power_of_two() || !super::primes::is_ntt_friendly(p, n) {
            return None;
        }
        if let Some(plan) = tfhe_ntt::prime64::Plan::try_new(n, p) {
            // fwd(X)[0] = ψ^(2·bitrev(0)+1) = ψ: read off the crate's root.
            let mut x = vec![0u64; n];
            x[1] = 1;
            plan.fwd(&mut x);
            let psi = x[0];
            return Some(NttPlan {
                n,
                psi,
                engine: Arc::new(Engine::Fast(plan, own_kernel(n, &modulus, psi))),
                modulus,
            });
        }
        let psi = primitive_root_2n(&modulus, n)?;
        let pows = (0..2 * n as u64).map(|k| modulus.pow(psi, k)).collect();
        Some(NttPlan {
            n,
            modulus,
            psi,
            engine: Arc::new(Engine::Reference(pows)),
        })
    }

    /// Transform size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The modulus.
    pub fn modulus(&self) -> &Modulus {
        &self.modulus
    }

    /// The primitive 2n-th root ψ this plan evaluates at.
    pub fn psi(&self) -> u64 {
        self.psi
    }

    /// Coefficients (standard order, < p) → evaluations (bit-reversed order).
    pub fn fwd(&self, a: &mut [u64]) {
        match &*self.engine {
            #[cfg(target_arch = "x86_64")]
            Engine::Fast(_, Some(k)) if k.plain_fwd() => on_kernel!(k, fwd(a)),
            Engine::Fast(plan, _) => plan.fwd(a),
            Engine::Reference(pows) => {
                let out = transform(a, pows, &self.modulus, 1);
                a.copy_from_slice(&out);
            }
        }
    }

    /// out ← fwd(lift(x)), lift(x) the centered residue of x < q brought to
    /// this prime: a ModUp or ModDown step for a single-prime source. Our
    /// kernel lifts inside its first pass (for q/2 < p, and a 60-bit q on
    /// a 41-bit prime).
    pub fn fwd_lifted(&self, out: &mut [u64], x: &[u64], q: u64) {
        #[cfg(target_arch = "x86_64")]
        if let Engine::Fast(_, Some(k)) = &*self.engine
            && on_kernel!(k, lifts(q))
        {
            return on_kernel!(k, fwd_lifted(out, x, q));
        }
        super::simd::lift_centered(out, x, q, &self.modulus);
        self.fwd(out);
    }

    /// out ← inv(src), leaving src as it is: our kernel reads it in
    /// its first pass instead of after a copy.
    pub fn inv_into(&self, out: &mut [u64], src: &[u64]) {
        #[cfg(target_arch = "x86_64")]
        if let Engine::Fast(_, Some(k)) = &*self.engine {
            return on_kernel!(k, inv_into(out, src));
        }
        out.copy_from_slice(src);
        self.inv(out);
    }

    /// Evaluations (bit-reversed) → coefficients, normalized (divided by n).
    pub fn inv(&self, a: &mut [u64]) {
        match &*self.engine {
            #[cfg(target_arch = "x86_64")]
            Engine::Fast(_, Some(k)) => on_kernel!(k, inv(a)),
            Engine::Fast(plan, _) => {
                plan.inv(a);
                plan.normalize(a);
            }
            Engine::Reference(pows) => {
                let m = &self.modulus;
                let n_inv = m.inv(self.n as u64).unwrap_or(1); // n | p − 1, so n is invertible
                let mut out = vec![0u64; self.n];
                let bits = self.n.trailing_zeros();
                let two_n = 2 * self.n;
                for (k, o) in out.iter_mut().enumerate() {
                    let mut acc = 0u64;
                    for (j, &v) in a.iter().enumerate() {
                        let e = ((2 * bitrev(j, bits) + 1) * k) % two_n;
                        acc = m.add(acc, m.mul(v, pows[(two_n - e) % two_n]));
                    }
                    *o = m.mul(acc, n_inv);
                }
                a.copy_from_slice(&out);
            }
        }
    }

    /// `out[i] ← a[i]·b[i]` mod p (all inputs < p): on our inner-product
    /// kernel where it is vectorized (IFMA; AVX2 for p < 2^45), else
    /// tfhe-ntt's (AVX2 where the CPU has it).
    pub fn mul_into(&self, out: &mut [u64], a: &[u64], b: &[u64]) {
        match &*self.engine {
            Engine::Fast(..) if super::simd::dot_products_vectorized(&self.modulus) => {
                super::simd::dot_products([out], &[a], [&[b]], &self.modulus);
            }
            Engine::Fast(plan, _) => {
                out.fill(0);
                plan.mul_accumulate(out, a, b);
            }
            Engine::Reference(_) => {
                let m = &self.modulus;
                for ((c, &x), &y) in out.iter_mut().zip(a).zip(b) {
                    *c = m.mul(x, y);
                }
            }
        }
    }
}

/// Our kernel for p in the class in force: the AVX-512 IFMA one, else the
/// AVX2 one, else none.
#[cfg(target_arch = "x86_64")]
fn own_kernel(n: usize, m: &Modulus, psi: u64) -> Own {
    if let Some(h) = harvey::Harvey::new(n, m, psi) {
        return Some(Kernel::Harvey(Box::new(h)));
    }
    avx2::Avx2Ntt::new(n, m, psi).map(|a| Kernel::Avx2(Box::new(a)))
}

#[cfg(not(target_arch = "x86_64"))]
fn own_kernel(_: usize, _: &Modulus, _: u64) -> Own {
    None
}

fn transform(a: &[u64], pows: &[u64], m: &Modulus, _sign: i32) -> Vec<u64> {
    let n = a.len();
    let bits = n.trailing_zeros();
    let two_n = 2 * n;
    (0..n)
        .map(|j| {
            let r = 2 * bitrev(j, bits) + 1;
            a.iter().enumerate().fold(0u64, |acc, (k, &v)| {
                m.add(acc, m.mul(v, pows[(r * k) % two_n]))
            })
        })
        .collect()
}

/// The O(n²) negacyclic NTT with root ψ, in the same bit-reversed order as
/// [`NttPlan::fwd`]: `out[j] = a(ψ^(2·bitrev(j)+1))`. A test oracle.
pub fn reference_fwd(a: &[u64], psi: u64, m: &Modulus) -> Vec<u64> {
    let n = a.len();
    let pows: Vec<u64> = (0..2 * n as u64).map(|k| m.pow(psi, k)).collect();
    transform(a, &pows, m, 1)
}

/// Schoolbook negacyclic product a·b mod (X^n + 1, p). A test oracle.
pub fn schoolbook_negacyclic(a: &[u64], b: &[u64], m: &Modulus) -> Vec<u64> {
    let n = a.len();
    let mut out = vec![0u64; n];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            let t = m.mul(x, y);
            let k = i + j;
            if k < n {
                out[k] = m.add(out[k], t);
            } else {
                out[k - n] = m.sub(out[k - n], t);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::primes::ntt_primes;
    use proptest::prelude::*;

    fn random_poly(n: usize, p: u64, seed: u64) -> Vec<u64> {
        let mut s = seed | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                s % p
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn plan_agrees_with_reference_and_inverts(log_n in 2u32..7, bits in 30u32..62, seed in any::<u64>()) {
            let n = 1usize << log_n;
            let p = ntt_primes(bits, n, 1, &[]).unwrap()[0];
            let plan = NttPlan::new(n, p).unwrap();
            let a = random_poly(n, p, seed);
            let mut f = a.clone();
            plan.fwd(&mut f);
            prop_assert_eq!(&f, &reference_fwd(&a, plan.psi(), plan.modulus()));
            let mut g = vec![0u64; n];
            plan.inv_into(&mut g, &f);
            plan.inv(&mut f);
            prop_assert_eq!(&f, &a);
            prop_assert_eq!(&g, &a);
        }

        #[test]
        fn ntt_product_is_negacyclic(log_n in 2u32..7, bits in 30u32..62, seed in any::<u64>()) {
            let n = 1usize << log_n;
            let p = ntt_primes(bits, n, 1, &[]).unwrap()[0];
            let plan = NttPlan::new(n, p).unwrap();
            let (a, b) = (random_poly(n, p, seed), random_poly(n, p, seed ^ 0xdead));
            let (mut fa, mut fb) = (a.clone(), b.clone());
            plan.fwd(&mut fa);
            plan.fwd(&mut fb);
            let mut c = vec![7u64; n];
            plan.mul_into(&mut c, &fa, &fb);
            plan.inv(&mut c);
            prop_assert_eq!(c, schoolbook_negacyclic(&a, &b, plan.modulus()));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// The fused lift equals lift-then-transform, for sources smaller and
        /// larger than the target prime (our kernel's conditional addition,
        /// its fold for a wide source on a narrow prime, and the fallback),
        /// at every number of outer passes, including the values around q/2
        /// and q − 1.
        #[test]
        fn fwd_lifted_is_lift_then_fwd(
            log_n in 4u32..16,
            bits in 30u32..62,
            from_bits in 30u32..62,
            seed in any::<u64>(),
        ) {
            let n = 1usize << log_n;
            let p = ntt_primes(bits, n, 1, &[]).unwrap()[0];
            let q = ntt_primes(from_bits, n, 1, &[p]).unwrap()[0];
            let mut x = random_poly(n, q, seed);
            x[..4].copy_from_slice(&[q / 2, q / 2 + 1, q - 1, 0]);
            let mut want = vec![0u64; n];
            let oracle = tfhe_ntt::prime64::Plan::try_new(n, p).unwrap();
            crate::math::simd::scalar::lift_centered(&mut want, &x, q, &Modulus::new(p).unwrap());
            oracle.fwd(&mut want);
            for class in crate::math::simd_class::SimdClass::supported() {
                let got = class.scope(|| {
                    let plan = NttPlan::new(n, p).unwrap();
                    let mut got = vec![0u64; n];
                    plan.fwd_lifted(&mut got, &x, q);
                    got
                }).unwrap();
                prop_assert_eq!(&got, &want, "class {}", class);
            }
        }
    }

    /// Whether our kernel runs this plan's transforms.
    #[cfg(target_arch = "x86_64")]
    fn uses_own_kernel(plan: &NttPlan) -> bool {
        matches!(&*plan.engine, Engine::Fast(_, Some(_)))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(40))]
        /// Galois permutations and seeded ciphertexts depend on the exact
        /// output, so our kernel must equal tfhe-ntt bit for bit in both
        /// widths (including on all-(p − 1) inputs, the lazy ranges' worst
        /// case), for plans built in every SIMD class this CPU has.
        #[test]
        fn own_kernel_matches_tfhe_bit_for_bit(
            log_n in 4u32..16,
            bits in 30u32..62,
            which in 0usize..4,
            seed in any::<u64>(),
            extreme in any::<bool>(),
        ) {
            for class in crate::math::simd_class::SimdClass::supported() {
            class.scope(|| -> Result<(), TestCaseError> {
                let n = 1usize << log_n;
                let p = ntt_primes(bits, n, 4, &[]).unwrap()[which];
                let plan = NttPlan::new(n, p).unwrap();
                #[cfg(target_arch = "x86_64")]
                prop_assert_eq!(
                    uses_own_kernel(&plan),
                    (p < 1 << 61 && harvey::kernel_available())
                        || (avx2::takes(n, p) && avx2::kernel_available())
                );
                let oracle = tfhe_ntt::prime64::Plan::try_new(n, p).unwrap();
                let a = if extreme { vec![p - 1; n] } else { random_poly(n, p, seed) };
                let (mut got, mut want) = (a.clone(), a.clone());
                plan.fwd(&mut got);
                oracle.fwd(&mut want);
                prop_assert_eq!(&got, &want);
                let e = if extreme { vec![p - 1; n] } else { random_poly(n, p, seed ^ 0xbeef) };
                let mut into = vec![0u64; n];
                plan.inv_into(&mut into, &e);
                let (mut got, mut want) = (e.clone(), e);
                plan.inv(&mut got);
                oracle.inv(&mut want);
                oracle.normalize(&mut want);
                prop_assert_eq!(&got, &want);
                prop_assert_eq!(&into, &want);
                plan.fwd(&mut got);
                oracle.fwd(&mut want);
                prop_assert_eq!(got, want);
            Ok(())
            }).unwrap()?;
            }
        }
    }

    #[test]
    fn refuses_unfriendly_primes() {
        assert!(NttPlan::new(16, 113).is_none()); // 113 ≢ 1 mod 32
        assert!(NttPlan::new(16, 97).is_some());
        assert!(NttPlan::new(12, 97).is_none());
    }
}
