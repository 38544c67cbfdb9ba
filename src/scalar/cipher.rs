//! `Cipher`: a CKKS ciphertext bound to the cloud's evaluation context.
//!
//! Products are lazy, in the manner of OpenFHE's FLEXIBLEAUTO: a product is
//! left as a degree-2 tensor at scale s_a·s_b, neither relinearized nor
//! rescaled, and is only relinearized and rescaled (one fused step) when it
//! becomes a factor of another product. Additions of products and of fresh
//! values meet at one level by an exact integer lift (see
//! [`Evaluator::align`]). What the cloud sends back is decrypted as it is:
//! a value that is only added to and then decrypted never pays for a key
//! switch, and the last product of a sample spends no level.
//!
//! The context is an [`Evaluator`]: public parameters and evaluation keys
//! only, so nothing reachable from a `Cipher` can decrypt. An operation that
//! fails (levels exhausted, scale out of range, parameter mismatch) does not
//! panic: the result carries a [`Fault`] naming the operation, later
//! operations propagate it, and it surfaces as an `Err` when the value is
//! decoded or sent.

use super::{Fault, Scalar};
use crate::ckks::{Ciphertext, CkksError, Evaluator};
use std::sync::{Arc, OnceLock};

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
    /// A degree-2 tensor whose relinearization waits for its consumer
    /// ([`Scalar::relinearized`], every check already passed): the trimmed
    /// wire form does it straight into coefficient form
    /// ([`Evaluator::relinearize_trimmed`]), anything else first
    /// relinearizes it once (`done`, shared by the clones).
    Relinearizing {
        ctx: Arc<Evaluator>,
        tensor: Arc<Ciphertext>,
        done: Arc<OnceLock<Result<Arc<Ciphertext>, Fault>>>,
    },
    /// A plain constant that has not met a ciphertext yet: `zero()`,
    /// `one()`, sums of nothing. Meeting a ciphertext it becomes a constant
    /// operation (`add_const`, `mul_const`); it is never encrypted.
    Const(f64),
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

    /// The plain constant `c`, which materializes as a constant operation
    /// when it meets a ciphertext (see `scalar_ops!`); not finite gives a
    /// faulted value.
    pub fn constant(c: f64) -> Self {
        if c.is_finite() {
            Cipher(Inner::Const(c))
        } else {
            Cipher(Inner::Failed(Fault::new(
                "constant",
                format!("{c} is not a finite number"),
            )))
        }
    }

    /// The value of a constant that has not met a ciphertext.
    pub fn as_const(&self) -> Option<f64> {
        match self.0 {
            Inner::Const(c) => Some(c),
            _ => None,
        }
    }

    /// Known to be zero: only the constant 0 (the cloud cannot tell what a
    /// ciphertext holds).
    fn known_zero(&self) -> bool {
        self.as_const() == Some(0.0)
    }

    /// The ciphertext, or the fault of the first operation that failed (a
    /// constant that never met a ciphertext has none to send).
    pub fn ciphertext(&self) -> Result<&Ciphertext, Fault> {
        match &self.0 {
            Inner::Ok { ct, .. } => Ok(ct),
            Inner::Relinearizing { .. } => self.shared().map(|(_, ct)| ct.as_ref()),
            Inner::Const(c) => Err(Self::unmaterialized(*c)),
            Inner::Failed(f) => Err(f.clone()),
        }
    }

    /// The context and the shared ciphertext (a pending relinearization
    /// done now, once), or the fault.
    fn shared(&self) -> Result<(&Arc<Evaluator>, &Arc<Ciphertext>), Fault> {
        match &self.0 {
            Inner::Ok { ctx, ct } => Ok((ctx, ct)),
            Inner::Relinearizing { ctx, tensor, done } => done
                .get_or_init(|| {
                    ctx.relinearize(tensor)
                        .map(Arc::new)
                        .map_err(|e| fault("relinearize", e))
                })
                .as_ref()
                .map(|ct| (ctx, ct))
                .map_err(Fault::clone),
            Inner::Const(c) => Err(Self::unmaterialized(*c)),
            Inner::Failed(f) => Err(f.clone()),
        }
    }

    /// The context and the ciphertext (a pending relinearization done
    /// now, see [`Cipher::shared`]), or the fault.
    fn into_parts(self) -> Result<(Arc<Evaluator>, Arc<Ciphertext>), Fault> {
        match self.0 {
            Inner::Ok { ctx, ct } => Ok((ctx, ct)),
            Inner::Const(c) => Err(Self::unmaterialized(c)),
            Inner::Failed(f) => Err(f),
            Inner::Relinearizing { .. } => self.shared().map(|(c, ct)| (c.clone(), ct.clone())),
        }
    }

    /// The tensor and context of a relinearization [`Scalar::relinearized`]
    /// left pending, for a consumer that relinearizes it in its own form.
    pub fn pending_relinearization(&self) -> Option<(&Arc<Evaluator>, &Ciphertext)> {
        match &self.0 {
            Inner::Relinearizing { ctx, tensor, .. } => Some((ctx, tensor)),
            _ => None,
        }
    }

    /// The evaluation context the value was computed under (the plant
    /// tells values made under replaced keys by it), if it was computed.
    pub fn context(&self) -> Option<&Arc<Evaluator>> {
        match &self.0 {
            Inner::Ok { ctx, .. } | Inner::Relinearizing { ctx, .. } => Some(ctx),
            Inner::Const(_) | Inner::Failed(_) => None,
        }
    }

    /// Consumes the value into its ciphertext (to serialize and send it).
    pub fn into_ciphertext(self) -> Result<Ciphertext, Fault> {
        self.into_parts().map(|(_, ct)| Arc::unwrap_or_clone(ct))
    }

    fn unmaterialized(c: f64) -> Fault {
        Fault::new(
            "ciphertext",
            format!("the constant {c} never met a ciphertext, so there is none to send"),
        )
    }

    /// Remaining level, if the value was computed.
    pub fn level(&self) -> Option<usize> {
        match &self.0 {
            // The same as its relinearization's, without doing it.
            Inner::Relinearizing { tensor, .. } => Some(tensor.level()),
            _ => self.ciphertext().ok().map(Ciphertext::level),
        }
    }

    /// Applies a linear evaluator operation to `self` and `others` (the
    /// first fault wins).
    fn linear(
        self,
        others: &[&Cipher],
        op: &'static str,
        f: impl FnOnce(&Evaluator, &Ciphertext, &[&Ciphertext]) -> Result<Ciphertext, CkksError>,
    ) -> Self {
        let (ctx, ct) = match self.into_parts() {
            Ok(parts) => parts,
            Err(f) => return Cipher::from_fault(f),
        };
        let mut rest = Vec::with_capacity(others.len());
        for o in others {
            match o.ciphertext() {
                Ok(ct) => rest.push(ct),
                Err(g) => return Cipher(Inner::Failed(g)),
            }
        }
        let r = f(&ctx, &ct, &rest);
        Self::from_result(op, ctx, r)
    }

    /// self ∘ rhs, in place when this value holds the only reference to its
    /// ciphertext (the usual case in `a + &b`), else into a new one.
    fn assign(
        self,
        rhs: &Cipher,
        op: &'static str,
        in_place: impl FnOnce(&Evaluator, &mut Ciphertext, &Ciphertext) -> Result<(), CkksError>,
        out_of_place: impl FnOnce(&Evaluator, &Ciphertext, &Ciphertext) -> Result<Ciphertext, CkksError>,
    ) -> Self {
        let (ctx, ct) = match self.into_parts() {
            Ok(parts) => parts,
            Err(f) => return Cipher::from_fault(f),
        };
        let b = match rhs.ciphertext() {
            Ok(ct) => ct,
            Err(g) => return Cipher(Inner::Failed(g)),
        };
        let r = match Arc::try_unwrap(ct) {
            Ok(mut a) => in_place(&ctx, &mut a, b).map(|()| a),
            Err(shared) => out_of_place(&ctx, &shared, b),
        };
        Self::from_result(op, ctx, r)
    }

    /// The context and the ciphertexts of a slice — each settled (see
    /// [`Evaluator::settle`]) when `settle` — or the first fault.
    fn factors(
        op: &'static str,
        xs: &[&Cipher],
        settle: bool,
    ) -> Result<(Arc<Evaluator>, Vec<Arc<Ciphertext>>), Fault> {
        let mut ctx = None;
        let mut cts = Vec::with_capacity(xs.len());
        for x in xs {
            let (c, ct) = x.shared()?;
            ctx.get_or_insert_with(|| c.clone());
            // A settled value is shared, not copied.
            let settled = if settle && c.needs_settling(ct) {
                Arc::new(c.settle(ct).map_err(|e| fault(op, e))?)
            } else {
                Arc::clone(ct)
            };
            cts.push(settled);
        }
        ctx.map(|c| (c, cts))
            .ok_or_else(|| Fault::new(op, "an empty sum has no evaluation context"))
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

    /// Σ aᵢ·bᵢ as one pending tensor.
    fn products(op: &'static str, a: &[&Cipher], b: &[&Cipher]) -> Self {
        match (Self::factors(op, a, true), Self::factors(op, b, true)) {
            (Ok((ctx, a)), Ok((_, b))) => {
                let a: Vec<&Ciphertext> = a.iter().map(|c| c.as_ref()).collect();
                let b: Vec<&Ciphertext> = b.iter().map(|c| c.as_ref()).collect();
                let r = ctx.dot_tensor(&a, &b);
                Self::from_result(op, ctx, r)
            }
            (Err(f), _) | (_, Err(f)) => Self::from_fault(f),
        }
    }

    /// Σ cᵢ·bᵢ: exact small integers leave the values as they are; other
    /// constants are encoded at the factors' scales (a pending result).
    fn const_products(op: &'static str, c: &[f64], b: &[&Cipher]) -> Self {
        let exact = c.iter().all(|&k| crate::ckks::is_exact_integer(k));
        match Self::factors(op, b, !exact) {
            Ok((ctx, b)) => {
                let b: Vec<&Ciphertext> = b.iter().map(|c| c.as_ref()).collect();
                let r = ctx.dot_const_unrescaled(&b, c);
                Self::from_result(op, ctx, r)
            }
            Err(f) => Self::from_fault(f),
        }
    }
}

impl Scalar for Cipher {
    fn from_fault(f: Fault) -> Self {
        Cipher(Inner::Failed(f))
    }

    fn fault(&self) -> Option<Fault> {
        match &self.0 {
            Inner::Failed(f) => Some(f.clone()),
            _ => None,
        }
    }

    /// One tensor sum, left pending (relinearized and rescaled only if it
    /// is multiplied again).
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        if a.iter().chain(b).any(|x| x.as_const().is_some()) {
            return super::fold_dot(a, b);
        }
        Self::products("dot", a, b)
    }

    /// The tensor of the factors as they are when the engine can form it
    /// (same level, degree ≤ 3, scale below Q_ℓ); otherwise the product
    /// `*` forms. `Bound::mul_output` decides the same way.
    fn mul_output(&self, rhs: &Self) -> Self {
        if let (Inner::Ok { ctx, ct: a }, Inner::Ok { ct: b, .. }) = (&self.0, &rhs.0)
            && a.level() == b.level()
            && let Ok(t) = ctx.tensor(a, b)
        {
            return Cipher::new(ctx.clone(), t);
        }
        self.clone() * rhs
    }

    /// A degree-2 tensor relinearized, its scale kept: checked now, the key
    /// switch left to the consumer (see `Inner::Relinearizing`).
    fn relinearized(&self) -> Self {
        match &self.0 {
            Inner::Ok { ctx, ct } if ct.degree() == 2 => match ctx.check_relinearize(ct) {
                Ok(()) => Cipher(Inner::Relinearizing {
                    ctx: ctx.clone(),
                    tensor: ct.clone(),
                    done: Arc::new(OnceLock::new()),
                }),
                Err(e) => Cipher(Inner::Failed(fault("relinearize", e))),
            },
            _ => self
                .clone()
                .linear(&[], "relinearize", |ev, a, _| ev.relinearize(a)),
        }
    }

    /// All constants encoded at once, left pending.
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        if b.iter().any(|x| x.as_const().is_some()) {
            return super::fold_dot_const(c, b);
        }
        Self::const_products("dot_const", c, b)
    }
}

impl Cipher {
    fn add_value(self, rhs: &Cipher) -> Cipher {
        self.assign(
            rhs,
            "add",
            |ev, a, b| ev.add_assign(a, b),
            |ev, a, b| ev.add(a, b),
        )
    }

    fn sub_value(self, rhs: &Cipher) -> Cipher {
        self.assign(
            rhs,
            "sub",
            |ev, a, b| ev.sub_assign(a, b),
            |ev, a, b| ev.sub(a, b),
        )
    }

    fn mul_value(self, rhs: &Cipher) -> Cipher {
        Cipher::products("mul", &[&self], &[rhs])
    }

    fn neg_value(self) -> Cipher {
        self.linear(&[], "neg", |ev, a, _| ev.neg(a))
    }

    fn add_const(self, c: f64) -> Cipher {
        self.linear(&[], "add_const", |ev, a, _| ev.add_const(a, c))
    }

    fn sub_const(self, c: f64) -> Cipher {
        self.linear(&[], "sub_const", |ev, a, _| ev.add_const(a, -c))
    }

    fn mul_const(self, c: f64) -> Cipher {
        Cipher::const_products("mul_const", &[c], &[&self])
    }
}

crate::scalar_ops!(Cipher);

/// Equality of representations, never of plaintexts (which the cloud
/// cannot see): equal constants, or the same ciphertext (shared, or equal
/// parts under the same context), or equal faults.
impl PartialEq for Cipher {
    fn eq(&self, other: &Cipher) -> bool {
        match (&self.0, &other.0) {
            (Inner::Const(a), Inner::Const(b)) => a == b,
            (Inner::Ok { ctx: c, ct: a }, Inner::Ok { ctx: d, ct: b })
            | (
                Inner::Relinearizing {
                    ctx: c, tensor: a, ..
                },
                Inner::Relinearizing {
                    ctx: d, tensor: b, ..
                },
            ) => Arc::ptr_eq(c, d) && (Arc::ptr_eq(a, b) || a == b),
            (Inner::Failed(a), Inner::Failed(b)) => a == b,
            _ => false,
        }
    }
}

/// A ciphertext and the evaluator it is bound to: what the cloud computes
/// with.
impl crate::ckks::public::sealed::Sealed for Cipher {}
impl crate::ckks::CloudHeld for Cipher {}
