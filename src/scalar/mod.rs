//! The one generic code path: observers and controllers are written once
//! against [`Scalar`] and run with `f64` (clear), `Fixed` (quantized),
//! `Cipher` (CKKS) or `Bound` (noise and depth prediction).
//!
//! `Scalar` deliberately has no division, no `sin`, no comparison: what the
//! cloud computes must be a polynomial circuit, and the type system keeps it
//! so. Anything nonlinear is a plant-side feature (see `flat`).

#![warn(missing_docs)]

pub mod bound;
pub mod fixed;
pub mod noise;
mod ops;

/// Re-exported for [`scalar_ops!`](crate::scalar_ops) and for generic code
/// that names `Zero`/`One`.
pub use num_traits;

pub use bound::Bound;
pub use fixed::Fixed;
pub use noise::{
    CkksNoiseParams, FreshEncryption, HIGH_PROBABILITY_SIGMAS, NoiseModel, NoiseModelError,
    Tightness, UNLIMITED_LEVEL, coefficient_std,
};
mod cipher;
mod domain;

pub use cipher::Cipher;
pub use domain::{
    Clear, Decryption, DecryptionReport, Domain, DomainError, Encrypted, Predicted, Quantized,
    Replies, Reply, SessionKeys, Traffic, cipher_reply_bytes, reply_bytes,
};

use num_traits::{One, Zero};
use std::fmt::Debug;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// Why a scalar computation failed. A failed value carries its fault through
/// later operations (like NaN, but explicit) until it is decoded or sent,
/// where it surfaces as an `Err` naming the operation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{op} failed: {reason}")]
pub struct Fault {
    /// The operation that failed first (`"mul"`, `"dot"`, `"rescale"`, ...).
    pub op: &'static str,
    /// What was wrong, in words.
    pub reason: String,
}

impl Fault {
    /// A fault of operation `op` for `reason`.
    pub fn new(op: &'static str, reason: impl Into<String>) -> Self {
        Fault {
            op,
            reason: reason.into(),
        }
    }
}

/// The length rule of every sum of products: two non-empty slices of equal
/// length (`a`, `b` are the lengths), else a fault of `op`.
pub(crate) fn check_lengths(op: &'static str, a: usize, b: usize) -> Result<(), Fault> {
    if a != b || a == 0 {
        return Err(Fault::new(
            op,
            format!("needs two non-empty slices of equal length, got {a} and {b}"),
        ));
    }
    Ok(())
}

/// A commutative ring element the cloud can compute with: the clear value,
/// a fixed-point value, a ciphertext or a noise bound.
///
/// Operators take the right operand by value or by reference, and plain `f64`
/// constants on the right (`e * k`), so generic code reads like the
/// mathematics; the concrete types also take constants on the left
/// (`2.0 * x`), which Rust cannot promise for a type parameter. The
/// ecosystem's traits are supertraits: num-traits' [`Zero`]/[`One`], `+=`,
/// `-=`, `*=`, [`Sum`], and `'static + PartialEq`, so that nalgebra's
/// `Matrix<S> * Vector<S>` compiles for any `S: Scalar`. A value that cannot
/// be made from a number alone (a ciphertext needs a context, a fixed-point
/// word its fractional bits) has a *constant* form that materializes when it
/// meets a value (see `scalar_ops!`): `zero()` is the constant 0, and
/// `is_zero` is true only for a value known to be 0. `==` compares
/// representations (for a ciphertext: the same ciphertext), never the hidden
/// plaintexts. Operations never panic: a value that could not be computed
/// carries a [`Fault`].
pub trait Scalar:
    'static
    + Clone
    + Debug
    + PartialEq
    + Zero
    + One
    + Sum
    + for<'a> Sum<&'a Self>
    + AddAssign
    + for<'a> AddAssign<&'a Self>
    + SubAssign
    + for<'a> SubAssign<&'a Self>
    + MulAssign
    + for<'a> MulAssign<&'a Self>
    + Add<Output = Self>
    + for<'a> Add<&'a Self, Output = Self>
    + Sub<Output = Self>
    + for<'a> Sub<&'a Self, Output = Self>
    + Mul<Output = Self>
    + for<'a> Mul<&'a Self, Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// A value that failed to compute (`f64`: NaN, the fault's text is lost).
    fn from_fault(fault: Fault) -> Self;

    /// The fault this value carries, if any (`f64` reports NaN as a fault).
    fn fault(&self) -> Option<Fault>;

    /// The sum of products Σ aᵢ·bᵢ. Ciphertexts override it to relinearize
    /// and rescale once for the whole sum instead of once per product.
    /// Slices of different or zero length give a faulted value.
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        fold_dot(a, b)
    }

    /// a·b for a value the cloud returns without multiplying it again. A
    /// ciphertext then leaves both factors as they are — a pending product
    /// times a fresh value is a degree-3 ciphertext, which the plant decrypts
    /// as is: no relinearization, no rescale on the cloud. Every other
    /// scalar simply multiplies.
    fn mul_output(&self, rhs: &Self) -> Self {
        self.clone() * rhs
    }

    /// The value as a reply leaves the cloud in its smallest form: a
    /// ciphertext's pending degree-2 tensor relinearized at its scale (one
    /// key switch, one polynomial fewer on the wire; the key switch's error
    /// is negligible at a product's scale), never rescaled. Plain scalars
    /// are already in that form.
    fn relinearized(&self) -> Self {
        self.clone()
    }

    /// The linear combination Σ cᵢ·bᵢ with plain constants (gains known in
    /// the clear). Same length rules as [`Scalar::dot`].
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        fold_dot_const(c, b)
    }
}

/// Σ aᵢ·bᵢ by the operators, one product at a time (the default of
/// [`Scalar::dot`], and what the types fall back to when a term is a
/// constant).
pub(crate) fn fold_dot<S: Scalar>(a: &[&S], b: &[&S]) -> S {
    if let Err(f) = check_lengths("dot", a.len(), b.len()) {
        return S::from_fault(f);
    }
    let first = a[0].clone() * b[0];
    a[1..]
        .iter()
        .zip(&b[1..])
        .fold(first, |acc, (x, y)| acc + (*x).clone() * *y)
}

/// Σ cᵢ·bᵢ by the operators (the default of [`Scalar::dot_const`]).
pub(crate) fn fold_dot_const<S: Scalar>(c: &[f64], b: &[&S]) -> S {
    if let Err(f) = check_lengths("dot_const", c.len(), b.len()) {
        return S::from_fault(f);
    }
    let first = b[0].clone() * c[0];
    c[1..]
        .iter()
        .zip(&b[1..])
        .fold(first, |acc, (k, y)| acc + (*y).clone() * *k)
}

/// The clear reference.
impl Scalar for f64 {
    fn from_fault(_: Fault) -> Self {
        f64::NAN
    }

    fn fault(&self) -> Option<Fault> {
        self.is_nan()
            .then(|| Fault::new("f64", "the clear computation produced NaN"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn affine<S: Scalar>(x: &S, y: &S) -> S {
        S::dot(&[x, y], &[y, y]) * 0.5 - x.clone() + 1.0
    }

    #[test]
    fn generic_code_runs_on_f64() {
        assert_eq!(affine(&2.0, &3.0), 0.5 * (6.0 + 9.0) - 2.0 + 1.0);
    }

    #[test]
    fn dot_of_mismatched_lengths_is_a_fault() {
        let v = f64::dot(&[&1.0], &[]);
        assert!(v.fault().is_some());
        assert!(f64::dot_const(&[], &[]).is_nan());
    }
}
