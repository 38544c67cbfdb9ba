//! The noise-budget tracker (Lattigo's "simulation evaluator" analogue): a
//! dry run of a circuit that predicts, before anything is encrypted, the
//! error, the levels and the scale each ciphertext will have.
//!
//! A `Bound` stands for a value in every lane of a ciphertext: it carries the
//! nominal (clear f64) value of one representative lane, a magnitude bound
//! ν ≥ |x| over all lanes, an absolute error bound ε in decoded units, the
//! level left, the depth consumed and the exact scale. Propagation follows
//! Lemma 1 with the constants of a [`NoiseModel`]; the rules are in `ops` and
//! derived in `docs/noise.md`. Like the ciphertext it mirrors, a `Bound`
//! that runs out of levels carries a [`Fault`] instead of panicking.

mod ops;

use std::fmt;
use std::sync::Arc;

use super::noise::NoiseModel;
use super::{Fault, Scalar};

/// Predicted value, error, level and scale of a (CKKS or fixed-point)
/// computation, or the fault the real computation would hit.
///
/// `==` compares predictions (every tracked quantity); a constant equals
/// only the same constant.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound(Result<Num, Fault>);

/// A tracked value, or a plain constant that has not met one (mirroring
/// `Cipher`'s constants: it becomes a constant operation when it does).
#[derive(Debug, Clone, PartialEq)]
enum Num {
    Live(Live),
    Const(f64),
}

/// The tracked quantities of a value that is still computable.
#[derive(Clone, PartialEq)]
struct Live {
    /// The clear values, one per lane (one entry: the same in every lane).
    nominal: Lanes,
    magnitude: f64,
    error: f64,
    level: usize,
    depth: usize,
    scale: f64,
    /// Degree in s of the ciphertext (2: a tensor not yet relinearized).
    degree: usize,
    model: Arc<NoiseModel>,
}

impl fmt::Debug for Live {
    // The model is shared by every value of a run; printing it each time
    // would bury the numbers.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Live")
            .field("nominal", &self.nominal)
            .field("magnitude", &self.magnitude)
            .field("error", &self.error)
            .field("level", &self.level)
            .field("depth", &self.depth)
            .field("scale", &self.scale)
            .field("degree", &self.degree)
            .finish()
    }
}

impl Live {
    /// `self` if its bounds are finite and fit the modulus at its level.
    fn checked(self, op: &'static str) -> Result<Live, Fault> {
        if !(self.magnitude.is_finite() && self.error.is_finite()) {
            return Err(Fault::new(op, "the magnitude or error bound is not finite"));
        }
        let need = ((self.magnitude + self.error) * self.scale).log2();
        let capacity = self.model.capacity_log2(self.level);
        // The engine refuses a scale ≥ Q_ℓ (capacity + 1 bits) outright.
        if need > capacity || self.scale.log2() >= capacity + 1.0 {
            return Err(Fault::new(
                op,
                format!(
                    "magnitude bound × scale = 2^{need:.1} exceeds the capacity 2^{capacity:.1} \
                     at level {}: the value may wrap",
                    self.level
                ),
            ));
        }
        Ok(self)
    }
}

impl Bound {
    /// A freshly encoded and encrypted value whose lanes hold `lanes`: the
    /// nominal values are the lanes (computed alongside, lane by lane), ν = max |lane|, ε the model's fresh noise, at the
    /// top level and the fresh scale. Empty or non-finite lanes give a fault.
    pub fn fresh(model: &Arc<NoiseModel>, lanes: &[f64]) -> Bound {
        if lanes.is_empty() {
            return Bound::from_live(Err(Fault::new("fresh", "no lanes to encode")));
        }
        if let Some(bad) = lanes.iter().find(|x| !x.is_finite()) {
            return Bound::from_live(Err(Fault::new(
                "fresh",
                format!("lane value {bad} is not finite"),
            )));
        }
        let live = Live {
            nominal: Lanes(lanes.to_vec()),
            magnitude: lanes.iter().fold(0.0, |m, x| m.max(x.abs())),
            error: model.fresh_error(),
            level: model.top_level(),
            depth: 0,
            scale: model.fresh_scale(),
            degree: 1,
            model: Arc::clone(model),
        };
        Bound::from_live(live.checked("fresh"))
    }

    /// A fresh value with one lane (or all lanes equal to `x`).
    pub fn fresh_value(model: &Arc<NoiseModel>, x: f64) -> Bound {
        Bound::fresh(model, &[x])
    }

    /// The plain constant `c` (exact, no level, no scale), mirroring
    /// `Cipher::constant`; not finite gives a faulted value.
    pub fn constant(c: f64) -> Bound {
        if c.is_finite() {
            Bound(Ok(Num::Const(c)))
        } else {
            Bound::from_fault(Fault::new(
                "constant",
                format!("{c} is not a finite number"),
            ))
        }
    }

    fn from_live(r: Result<Live, Fault>) -> Bound {
        Bound(r.map(Num::Live))
    }

    /// The tracked value, or the fault; a constant has none (the operators
    /// turn it into a constant operation before it gets here).
    fn live(&self, op: &'static str) -> Result<&Live, Fault> {
        match &self.0 {
            Ok(Num::Live(l)) => Ok(l),
            Ok(Num::Const(c)) => Err(Fault::new(
                op,
                format!("the constant {c} has no level or scale until it meets a value"),
            )),
            Err(f) => Err(f.clone()),
        }
    }

    fn as_const(&self) -> Option<f64> {
        match self.0 {
            Ok(Num::Const(c)) => Some(c),
            _ => None,
        }
    }

    /// Known to be zero: the constant 0, or a value whose every lane is
    /// exactly 0 with no error.
    fn known_zero(&self) -> bool {
        match &self.0 {
            Ok(Num::Const(c)) => *c == 0.0,
            Ok(Num::Live(l)) => l.magnitude == 0.0 && l.error == 0.0,
            Err(_) => false,
        }
    }

    fn get<T>(&self, f: impl FnOnce(&Live) -> T) -> Result<T, Fault> {
        self.live("inspect").map(f)
    }

    /// The clear value of lane 0, computed alongside.
    pub fn nominal(&self) -> Result<f64, Fault> {
        match self.as_const() {
            Some(c) => Ok(c),
            None => self.get(|l| l.nominal.0[0]),
        }
    }

    /// The clear values of every lane, computed alongside.
    pub fn nominals(&self) -> Result<Vec<f64>, Fault> {
        match self.as_const() {
            Some(c) => Ok(vec![c]),
            None => self.get(|l| l.nominal.0.clone()),
        }
    }

    /// ν: a bound on |exact value| over all lanes.
    pub fn magnitude(&self) -> Result<f64, Fault> {
        match self.as_const() {
            Some(c) => Ok(c.abs()),
            None => self.get(|l| l.magnitude),
        }
    }

    /// ε: a bound on |decoded − exact| over all lanes, decoded units (0 for
    /// a constant).
    pub fn error(&self) -> Result<f64, Fault> {
        match self.as_const() {
            Some(_) => Ok(0.0),
            None => self.get(|l| l.error),
        }
    }

    /// ε plus the noise the plant's decryption adds (the model's flooding,
    /// [`NoiseModel::with_decryption_noise`]): a bound on |decrypted − exact|.
    pub fn decrypted_error(&self) -> Result<f64, Fault> {
        self.get(|l| l.error + l.model.decryption_noise())
    }

    /// Degree in s of the ciphertext (1 settled, 2 a pending product, 3 a
    /// product returned as formed): a header field of the reply.
    pub fn degree(&self) -> Result<usize, Fault> {
        self.get(|l| l.degree)
    }

    /// Levels left (rescales still possible); [`UNLIMITED_LEVEL`](super::UNLIMITED_LEVEL)
    /// for fixed point.
    pub fn level(&self) -> Result<usize, Fault> {
        self.get(|l| l.level)
    }

    /// Rescales on the longest path from a fresh value (multiplicative depth).
    pub fn depth(&self) -> Result<usize, Fault> {
        self.get(|l| l.depth)
    }

    /// Levels the value needs below the top: those its rescales consumed,
    /// plus one per factor of Δ its scale carries beyond the first (a
    /// pending product at Δ² needs a prime above q_0 to decrypt, a
    /// degree-3 output at Δ³ two).
    pub fn levels_needed(&self) -> Result<usize, Fault> {
        self.get(|l| {
            let powers = (l.scale.log2() / l.model.fresh_scale().log2()).round();
            l.model.top_level().saturating_sub(l.level) + (powers as usize).saturating_sub(1)
        })
    }

    /// The exact scale the ciphertext will carry.
    pub fn scale(&self) -> Result<f64, Fault> {
        self.get(|l| l.scale)
    }

    /// Guaranteed bits of absolute precision, −log₂ ε (∞ when exact).
    pub fn precision_bits(&self) -> Result<f64, Fault> {
        self.get(|l| -l.error.log2())
    }

    /// The noise model this value is tracked under.
    pub fn model(&self) -> Result<Arc<NoiseModel>, Fault> {
        self.get(|l| Arc::clone(&l.model))
    }
}

impl Scalar for Bound {
    fn from_fault(fault: Fault) -> Self {
        Bound(Err(fault))
    }

    fn fault(&self) -> Option<Fault> {
        self.0.as_ref().err().cloned()
    }

    /// One tensor sum, relinearized and rescaled only when multiplied
    /// again, as the ciphertext does.
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        if a.iter().chain(b).any(|x| x.as_const().is_some()) {
            return super::fold_dot(a, b);
        }
        Bound::from_live(ops::dot("dot", a, b))
    }

    /// The factors' tensor as they are, when the engine forms it (see
    /// `Cipher::mul_output`), else as `*`.
    fn mul_output(&self, rhs: &Self) -> Self {
        match ops::output_product("mul", self, rhs) {
            Some(product) => Bound::from_live(product),
            None => self.clone() * rhs,
        }
    }

    /// A degree-2 tensor charged the relinearization's key switch at its
    /// own scale, as `Cipher::relinearized` performs it.
    fn relinearized(&self) -> Self {
        Bound::from_live(ops::relinearized("relinearize", self))
    }

    /// Constants encoded at the operands' scale, the rescale deferred
    /// (none needed when every constant is a small integer), as the
    /// ciphertext does.
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        if b.iter().any(|x| x.as_const().is_some()) {
            return super::fold_dot_const(c, b);
        }
        Bound::from_live(ops::dot_const("dot_const", c, b))
    }
}

/// Clear values lane by lane; a single entry stands for every lane (a
/// broadcast value), so values of one lane and of many combine.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Lanes(pub(super) Vec<f64>);

impl Lanes {
    /// Lane-wise `f`, broadcasting a single entry.
    pub(super) fn zip(&self, other: &Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
        let (a, b) = (&self.0, &other.0);
        let n = a.len().max(b.len());
        let at = |v: &Vec<f64>, i: usize| if v.len() == 1 { v[0] } else { v[i] };
        Lanes((0..n).map(|i| f(at(a, i), at(b, i))).collect())
    }

    /// Lane-wise `f` of one value.
    pub(super) fn map(&self, f: impl Fn(f64) -> f64) -> Lanes {
        Lanes(self.0.iter().map(|&x| f(x)).collect())
    }
}
