//! `Cipher`: a CKKS ciphertext bound to the cloud's evaluation context.
//!
//! The context is an [`Evaluator`]: public parameters and evaluation keys
//! only, so nothing reachable from a `Cipher` can decrypt. An operation that
//! fails (levels exhausted, scale out of range, parameter mismatch) does not
//! panic: the result carries a [`Fault`] naming the operation, later
//! operations propagate it, and it surfaces as an `Err` when the value is
//! decoded or sent.

use super::{Fault, Scalar};
use crate::ckks::{Ciphertext, CkksError, Evaluator};
use std::ops::{Add, Mul, Neg, Sub};
use std::sync::Arc;

/// A ciphertext (or the fault that prevented computing it).
#[derive(Clone, Debug)]
pub struct Cipher(Inner);

/// The ciphertext is shared: generic code clones values freely (as it would
/// f64s), and every operation makes a new ciphertext anyway.
#[derive(Clone, Debug)]
enum Inner {
    Ok {
        ctx: Arc<Evaluator>,
        ct: Arc<Ciphertext>,
    },
    Failed(Fault),
}

fn fault(op: &'static str, e: CkksError) -> Fault {
    Fault::new(op, e.to_string())
}

impl Cipher {
    /// Binds a ciphertext to the evaluation context that will compute on it.
    pub fn new(ctx: Arc<Evaluator>, ct: Ciphertext) -> Self {
        Cipher(Inner::Ok {
            ctx,
            ct: Arc::new(ct),
        })
    }

    /// The ciphertext, or the fault of the first operation that failed.
    pub fn ciphertext(&self) -> Result<&Ciphertext, Fault> {
        match &self.0 {
            Inner::Ok { ct, .. } => Ok(ct),
            Inner::Failed(f) => Err(f.clone()),
        }
    }

    /// Consumes the value into its ciphertext (to serialize and send it).
    pub fn into_ciphertext(self) -> Result<Ciphertext, Fault> {
        match self.0 {
            Inner::Ok { ct, .. } => Ok(Arc::unwrap_or_clone(ct)),
            Inner::Failed(f) => Err(f),
        }
    }

    /// Remaining level, if the value was computed.
    pub fn level(&self) -> Option<usize> {
        self.ciphertext().ok().map(Ciphertext::level)
    }

    /// Applies a unary evaluator operation.
    fn unary(
        self,
        op: &'static str,
        f: impl FnOnce(&Evaluator, &Ciphertext) -> Result<Ciphertext, CkksError>,
    ) -> Self {
        match self.0 {
            Inner::Ok { ctx, ct } => match f(&ctx, &ct) {
                Ok(ct) => Cipher(Inner::Ok {
                    ctx,
                    ct: Arc::new(ct),
                }),
                Err(e) => Cipher(Inner::Failed(fault(op, e))),
            },
            failed => Cipher(failed),
        }
    }

    /// Applies a binary evaluator operation; the first fault wins.
    fn binary(
        self,
        other: &Cipher,
        op: &'static str,
        f: impl FnOnce(&Evaluator, &Ciphertext, &Ciphertext) -> Result<Ciphertext, CkksError>,
    ) -> Self {
        match (&self.0, &other.0) {
            (Inner::Failed(_), _) => self,
            (_, Inner::Failed(g)) => Cipher(Inner::Failed(g.clone())),
            (Inner::Ok { .. }, Inner::Ok { ct: b, .. }) => self.unary(op, |ev, a| f(ev, a, b)),
        }
    }

    /// The context and ciphertexts of a slice, or the first fault.
    fn gather<'a>(xs: &[&'a Cipher]) -> Result<(Arc<Evaluator>, Vec<&'a Ciphertext>), Fault> {
        let mut ctx = None;
        let mut cts = Vec::with_capacity(xs.len());
        for x in xs {
            match &x.0 {
                Inner::Ok { ctx: c, ct } => {
                    ctx.get_or_insert_with(|| c.clone());
                    cts.push(ct.as_ref());
                }
                Inner::Failed(f) => return Err(f.clone()),
            }
        }
        ctx.map(|c| (c, cts))
            .ok_or_else(|| Fault::new("dot", "an empty sum has no evaluation context"))
    }

    fn from_result(
        op: &'static str,
        ctx: Arc<Evaluator>,
        r: Result<Ciphertext, CkksError>,
    ) -> Self {
        match r {
            Ok(ct) => Cipher::new(ctx, ct),
            Err(e) => Cipher(Inner::Failed(fault(op, e))),
        }
    }
}

impl Scalar for Cipher {
    fn from_fault(f: Fault) -> Self {
        Cipher(Inner::Failed(f))
    }

    fn fault(&self) -> Option<Fault> {
        self.ciphertext().err()
    }

    /// One tensor sum, one relinearization, one rescale.
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        match (Self::gather(a), Self::gather(b)) {
            (Ok((ctx, a)), Ok((_, b))) => {
                let r = ctx.dot(&a, &b);
                Self::from_result("dot", ctx, r)
            }
            (Err(f), _) | (_, Err(f)) => Self::from_fault(f),
        }
    }

    /// All constants encoded at once, one rescale.
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        match Self::gather(b) {
            Ok((ctx, b)) => {
                let r = ctx.dot_const(&b, c);
                Self::from_result("dot_const", ctx, r)
            }
            Err(f) => Self::from_fault(f),
        }
    }
}

macro_rules! binary_ops {
    ($($trait:ident $method:ident $eval:ident $name:literal;)*) => {$(
        impl $trait for Cipher {
            type Output = Cipher;
            fn $method(self, rhs: Cipher) -> Cipher {
                self.binary(&rhs, $name, |ev, a, b| ev.$eval(a, b))
            }
        }
        impl<'a> $trait<&'a Cipher> for Cipher {
            type Output = Cipher;
            fn $method(self, rhs: &'a Cipher) -> Cipher {
                self.binary(rhs, $name, |ev, a, b| ev.$eval(a, b))
            }
        }
    )*};
}

binary_ops! {
    Add add add "add";
    Sub sub sub "sub";
    Mul mul mul_relin_rescale "mul";
}

impl Neg for Cipher {
    type Output = Cipher;
    fn neg(self) -> Cipher {
        self.unary("neg", |ev, a| ev.neg(a))
    }
}

impl Add<f64> for Cipher {
    type Output = Cipher;
    fn add(self, c: f64) -> Cipher {
        self.unary("add_const", |ev, a| ev.add_const(a, c))
    }
}

impl Sub<f64> for Cipher {
    type Output = Cipher;
    fn sub(self, c: f64) -> Cipher {
        self.unary("sub_const", |ev, a| ev.add_const(a, -c))
    }
}

impl Mul<f64> for Cipher {
    type Output = Cipher;
    fn mul(self, c: f64) -> Cipher {
        self.unary("mul_const", |ev, a| ev.mul_const(a, c))
    }
}
