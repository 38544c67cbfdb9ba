//! Polynomials of Z_Q\[X\]/(X^N + 1) in RNS form, one limb per modulus.
//!
//! The representation is a type parameter: `RnsPoly<Coeff>` holds
//! coefficients, `RnsPoly<Ntt>` holds NTT evaluations, and the compiler
//! refuses to add or multiply the two. Storage is one flat `Vec<u64>`,
//! limb-major (limb i is `data[i·N .. (i+1)·N]`), every entry reduced modulo
//! its limb's prime. A polynomial does not know its moduli: the caller passes
//! the matching `&[Modulus]` / `&[NttPlan]` (the CKKS layer keeps them in
//! `Params`, per level).

use super::modular::{Modulus, ShoupConst};
use super::ntt::NttPlan;
use super::par;
use super::scratch::{self, Scratch};
use super::simd;
use super::words::Words;
use std::marker::PhantomData;

/// Coefficient representation (marker).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Coeff;
/// NTT (evaluation) representation (marker).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ntt;

/// An RNS polynomial in representation `R` ([`Coeff`] or [`Ntt`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RnsPoly<R> {
    pub(crate) n: usize,
    pub(crate) data: Words,
    _repr: PhantomData<R>,
}

/// The storage goes back to the thread's scratch pool, for the next output.
impl<R> Drop for RnsPoly<R> {
    fn drop(&mut self) {
        scratch::recycle(std::mem::take(&mut self.data).into_buffer());
    }
}

/// A polynomial derived from the secret key (a·s, s², σ(s), an error, a
/// decrypted message with its exact error): its words are zeroed before
/// its storage goes back to the scratch pool, so no later buffer starts
/// with secret data. Public polynomials (ciphertexts, keys the cloud
/// holds) keep the plain recycle of [`RnsPoly`]'s drop.
pub(crate) struct SecretPoly<R>(pub(crate) RnsPoly<R>);

impl<R> Drop for SecretPoly<R> {
    fn drop(&mut self) {
        zeroize::Zeroize::zeroize(&mut self.0.data[..]);
    }
}

impl<R> SecretPoly<R> {
    /// The polynomial itself, no longer zeroed on drop: for a result the
    /// caller takes charge of (a decrypted plaintext it asked for).
    pub(crate) fn reveal(mut self) -> RnsPoly<R> {
        let n = self.0.n;
        std::mem::replace(&mut self.0, RnsPoly::for_overwrite(n, 0))
    }
}

impl<R> std::ops::Deref for SecretPoly<R> {
    type Target = RnsPoly<R>;
    fn deref(&self) -> &RnsPoly<R> {
        &self.0
    }
}

impl<R> std::ops::DerefMut for SecretPoly<R> {
    fn deref_mut(&mut self) -> &mut RnsPoly<R> {
        &mut self.0
    }
}

impl<R> RnsPoly<R> {
    /// A polynomial with unspecified (stale, but initialized) contents, for
    /// an output that is written in full before it is read: storage from
    /// the scratch pool, with no zero-fill.
    pub(crate) fn for_overwrite(n: usize, limbs: usize) -> Self {
        RnsPoly {
            n,
            data: Scratch::take(n * limbs).into_words(),
            _repr: PhantomData,
        }
    }

    /// The zero polynomial with `limbs` limbs of degree bound `n`.
    pub fn zero(n: usize, limbs: usize) -> Self {
        RnsPoly {
            n,
            data: Words::zeroed(n * limbs),
            _repr: PhantomData,
        }
    }

    /// Wraps raw limb-major data; `None` unless n > 0 divides its length.
    /// The caller vouches that entries are reduced and in representation R.
    pub fn from_raw(n: usize, data: Vec<u64>) -> Option<Self> {
        (n > 0 && data.len().is_multiple_of(n)).then(|| RnsPoly {
            n,
            data: Words::from_vec(data),
            _repr: PhantomData,
        })
    }

    /// [`RnsPoly::from_raw`] for words built on [`Words::padded_vec`].
    pub(crate) fn from_padded(n: usize, data: Vec<u64>, off: usize) -> Option<Self> {
        let data = Words::from_padded(data, off);
        (n > 0 && data.len().is_multiple_of(n)).then_some(RnsPoly {
            n,
            data,
            _repr: PhantomData,
        })
    }

    /// Ring degree N.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of limbs.
    pub fn limb_count(&self) -> usize {
        self.data.len() / self.n
    }

    /// Limb i.
    pub fn limb(&self, i: usize) -> &[u64] {
        &self.data[i * self.n..(i + 1) * self.n]
    }

    /// Limb i, mutably.
    pub fn limb_mut(&mut self, i: usize) -> &mut [u64] {
        &mut self.data[i * self.n..(i + 1) * self.n]
    }

    /// The flat limb-major data.
    pub fn data(&self) -> &[u64] {
        &self.data
    }

    /// A copy of the first `limbs` limbs (dropping moduli from the top),
    /// without copying the rest.
    pub fn prefix(&self, limbs: usize) -> Self {
        let limbs = limbs.min(self.limb_count());
        RnsPoly {
            n: self.n,
            data: Words::copy_of(&self.data[..limbs * self.n]),
            _repr: std::marker::PhantomData,
        }
    }

    /// Keeps the first `limbs` limbs (dropping moduli from the top).
    pub fn truncate(&mut self, limbs: usize) {
        self.data.truncate(limbs * self.n);
    }

    /// self += other, limb by limb over the common limbs.
    pub fn add_assign(&mut self, other: &Self, moduli: &[Modulus]) {
        self.zip_apply(other, moduli, |m, a, b| m.add(a, b));
    }

    /// self −= other, limb by limb over the common limbs.
    pub fn sub_assign(&mut self, other: &Self, moduli: &[Modulus]) {
        self.zip_apply(other, moduli, |m, a, b| m.sub(a, b));
    }

    /// self = −self.
    pub fn neg_assign(&mut self, moduli: &[Modulus]) {
        let n = self.n;
        for (limb, m) in self.data.chunks_exact_mut(n).zip(moduli) {
            limb.iter_mut().for_each(|x| *x = m.neg(*x));
        }
    }

    /// Multiplies limb i by the constant `c[i]` (the same integer, reduced
    /// per limb); valid in both representations.
    pub fn mul_scalar_assign(&mut self, c: &[ShoupConst], moduli: &[Modulus]) {
        let n = self.n;
        for ((limb, m), &w) in self.data.chunks_exact_mut(n).zip(moduli).zip(c) {
            simd::mul_shoup_assign(limb, m, w);
        }
    }

    /// The product of limb i by the constant `c[i]`, limb by limb (each limb
    /// copied and multiplied while it is in cache, rather than a whole
    /// clone and a second pass).
    pub fn mul_scalar(&self, c: &[ShoupConst], moduli: &[Modulus]) -> Self {
        let n = self.n;
        let limbs = self.limb_count().min(moduli.len()).min(c.len());
        let mut out = RnsPoly::for_overwrite(n, limbs);
        for (((o, limb), m), &w) in out
            .data
            .chunks_exact_mut(n)
            .zip(self.data.chunks_exact(n))
            .zip(moduli)
            .zip(c)
        {
            o.copy_from_slice(limb);
            simd::mul_shoup_assign(o, m, w);
        }
        out
    }

    /// `self += c[i]·other` on limb i, over the common limbs (e.g. lifting a
    /// Q polynomial to P·x before a fused ModDown).
    pub fn add_scaled_assign(&mut self, other: &Self, c: &[ShoupConst], moduli: &[Modulus]) {
        let n = self.n;
        for (((a, b), m), &w) in self
            .data
            .chunks_exact_mut(n)
            .zip(other.data.chunks_exact(n))
            .zip(moduli)
            .zip(c)
        {
            simd::add_mul_shoup_assign(a, b, m, w);
        }
    }

    /// f(a, b) limb by limb into a new polynomial (one pass, no copy of a
    /// first), over the common limbs.
    pub fn zip_map(
        a: &Self,
        b: &Self,
        moduli: &[Modulus],
        f: impl Fn(&Modulus, u64, u64) -> u64,
    ) -> Self {
        let n = a.n;
        let limbs = a.limb_count().min(b.limb_count()).min(moduli.len());
        let mut out = RnsPoly::for_overwrite(n, limbs);
        for (((o, x), y), m) in out
            .data
            .chunks_exact_mut(n)
            .zip(a.data.chunks_exact(n))
            .zip(b.data.chunks_exact(n))
            .zip(moduli)
        {
            o.iter_mut()
                .zip(x.iter().zip(y))
                .for_each(|(o, (&x, &y))| *o = f(m, x, y));
        }
        out
    }

    fn zip_apply(
        &mut self,
        other: &Self,
        moduli: &[Modulus],
        f: impl Fn(&Modulus, u64, u64) -> u64,
    ) {
        let n = self.n;
        for ((a, b), m) in self
            .data
            .chunks_exact_mut(n)
            .zip(other.data.chunks_exact(n))
            .zip(moduli)
        {
            a.iter_mut().zip(b).for_each(|(x, &y)| *x = f(m, *x, y));
        }
    }

    fn relabel<S>(mut self) -> RnsPoly<S> {
        RnsPoly {
            n: self.n,
            data: std::mem::take(&mut self.data),
            _repr: PhantomData,
        }
    }
}

impl RnsPoly<Coeff> {
    /// Reduces signed coefficients into every limb.
    pub fn from_signed(coeffs: &[i64], moduli: &[Modulus]) -> Self {
        let n = coeffs.len();
        let mut out = RnsPoly::for_overwrite(n, moduli.len());
        par::for_each_limb(&mut out.data[..n * moduli.len()], n, |i, limb| {
            let m = &moduli[i];
            limb.iter_mut()
                .zip(coeffs)
                .for_each(|(o, &c)| *o = m.reduce_i64(c));
        });
        out
    }

    /// Reduces small signed coefficients (|c| < every modulus: errors,
    /// ternary values) into every limb without a division.
    pub fn from_small(coeffs: &[i64], moduli: &[Modulus]) -> Self {
        let n = coeffs.len();
        let mut out = RnsPoly::for_overwrite(n, moduli.len());
        for (limb, m) in out.data.chunks_exact_mut(n.max(1)).zip(moduli) {
            limb.iter_mut()
                .zip(coeffs)
                .for_each(|(o, &c)| *o = m.reduce_small(c));
        }
        out
    }

    /// Forward NTT of every limb.
    pub fn into_ntt(mut self, plans: &[NttPlan]) -> RnsPoly<Ntt> {
        let (n, limbs) = (self.n, self.limb_count().min(plans.len()));
        par::for_each_limb(&mut self.data[..limbs * n], n, |i, limb| plans[i].fwd(limb));
        self.relabel()
    }
}

impl RnsPoly<Ntt> {
    /// Inverse NTT of every limb.
    pub fn into_coeff(mut self, plans: &[NttPlan]) -> RnsPoly<Coeff> {
        let (n, limbs) = (self.n, self.limb_count().min(plans.len()));
        par::for_each_limb(&mut self.data[..limbs * n], n, |i, limb| plans[i].inv(limb));
        self.relabel()
    }

    /// The pointwise product a·b (limbs: the fewest of a, b, plans).
    pub fn mul(a: &Self, b: &Self, plans: &[NttPlan]) -> Self {
        let limbs = a.limb_count().min(b.limb_count()).min(plans.len());
        let mut c = RnsPoly::for_overwrite(a.n, limbs);
        par::for_each_limb(&mut c.data[..limbs * a.n], a.n, |k, limb| {
            plans[k].mul_into(limb, a.limb(k), b.limb(k))
        });
        c
    }

    /// The pointwise Σ aⱼ·bⱼ of two or more products with one modular
    /// reduction per coefficient (limbs: the fewest of the operands and
    /// plans); the middle part of a ciphertext tensor is such a sum.
    pub fn dot(terms: &[(&Self, &Self)], plans: &[NttPlan]) -> Self {
        if let [(a, b)] = terms {
            // One product: the plan's pointwise kernel.
            return Self::mul(a, b, plans);
        }
        // No terms: the zero polynomial (over every plan's limb).
        let n = terms
            .first()
            .map_or_else(|| plans.first().map_or(1, NttPlan::n), |(a, _)| a.n);
        let limbs = terms
            .iter()
            .map(|(a, b)| a.limb_count().min(b.limb_count()))
            .fold(plans.len(), usize::min);
        let mut c = RnsPoly::for_overwrite(n, limbs);
        par::for_each_limb(&mut c.data[..limbs * n], n, |k, limb| {
            let xs: Vec<&[u64]> = terms.iter().map(|(a, _)| a.limb(k)).collect();
            let ys: Vec<&[u64]> = terms.iter().map(|(_, b)| b.limb(k)).collect();
            simd::dot_products([limb], &xs, [&ys], plans[k].modulus());
        });
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ntt::schoolbook_negacyclic;
    use crate::math::primes::ntt_primes;

    #[test]
    fn ntt_product_matches_schoolbook_per_limb() {
        let n = 32;
        let ps = ntt_primes(45, n, 3, &[]).unwrap();
        let moduli: Vec<Modulus> = ps.iter().map(|&p| Modulus::new(p).unwrap()).collect();
        let plans: Vec<NttPlan> = ps.iter().map(|&p| NttPlan::new(n, p).unwrap()).collect();
        let a: Vec<i64> = (0..n as i64).map(|i| i * 7 - 100).collect();
        let b: Vec<i64> = (0..n as i64).map(|i| 3 - i * i).collect();
        let pa = RnsPoly::from_signed(&a, &moduli);
        let pb = RnsPoly::from_signed(&b, &moduli);
        let prod = RnsPoly::mul(
            &pa.clone().into_ntt(&plans),
            &pb.clone().into_ntt(&plans),
            &plans,
        )
        .into_coeff(&plans);
        for (i, m) in moduli.iter().enumerate() {
            assert_eq!(
                prod.limb(i),
                schoolbook_negacyclic(pa.limb(i), pb.limb(i), m).as_slice()
            );
        }
        let mut s = pa.clone();
        s.add_assign(&pb, &moduli);
        s.sub_assign(&pb, &moduli);
        assert_eq!(s, pa);
    }

    #[test]
    fn a_secret_polynomial_goes_back_to_the_pool_zeroed_a_public_one_as_is() {
        // A fresh thread: an empty pool, so the next take gets this buffer.
        std::thread::spawn(|| {
            let (n, limbs) = (64, 3);
            let fill = |p: &mut RnsPoly<Coeff>| p.data.iter_mut().for_each(|w| *w = 0xdead);
            let mut public = RnsPoly::<Coeff>::for_overwrite(n, limbs);
            fill(&mut public);
            drop(public);
            let mut reused = RnsPoly::<Coeff>::for_overwrite(n, limbs);
            assert!(
                reused.data.iter().all(|&w| w == 0xdead),
                "no zero-fill on the public path"
            );
            fill(&mut reused);
            drop(SecretPoly(reused));
            let next = RnsPoly::<Coeff>::for_overwrite(n, limbs);
            assert!(next.data.iter().all(|&w| w == 0));
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_dot_of_products_is_the_sum_of_the_products() {
        let n = 32;
        // A 60-bit and a 40-bit prime: the wide and the IFMA kernels.
        let mut ps = ntt_primes(60, n, 1, &[]).unwrap();
        ps.extend(ntt_primes(40, n, 1, &ps).unwrap());
        let moduli: Vec<Modulus> = ps.iter().map(|&p| Modulus::new(p).unwrap()).collect();
        let plans: Vec<NttPlan> = ps.iter().map(|&p| NttPlan::new(n, p).unwrap()).collect();
        let poly = |seed: i64| {
            let c: Vec<i64> = (0..n as i64).map(|i| (i * seed) % 1000 - 500).collect();
            RnsPoly::from_signed(&c, &moduli).into_ntt(&plans)
        };
        let (a, b, c, d, e, f) = (poly(3), poly(7), poly(11), poly(13), poly(17), poly(19));
        let dot = RnsPoly::dot(&[(&a, &b), (&c, &d), (&e, &f)], &plans);
        let mut sum = RnsPoly::mul(&a, &b, &plans);
        sum.add_assign(&RnsPoly::mul(&c, &d, &plans), &moduli);
        sum.add_assign(&RnsPoly::mul(&e, &f, &plans), &moduli);
        assert_eq!(dot, sum);
        assert_eq!(RnsPoly::dot(&[], &plans), RnsPoly::zero(n, 2));
    }
}
