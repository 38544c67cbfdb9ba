//! Automatic level and scale alignment for additions, and sums of products
//! (`dot`, `dot_const`) that relinearize and rescale once per sum.

use super::ciphertext::{Ciphertext, TensorCiphertext};
use super::error::CkksError;
use super::evaluator::{Evaluator, same_scale};
use std::borrow::Cow;

impl Evaluator {
    /// Brings `hi` (level > target, or equal level with a different scale)
    /// to `level` at a scale ≈ `scale`: drop to level + 1, multiply by
    /// K = round(scale·q_{level+1}/hi.scale), rescale. The recorded scale is
    /// hi.scale·K/q_{level+1}, within a relative 1/(2K) of `scale`.
    pub(crate) fn bring_to(
        &self,
        op: &'static str,
        hi: &Ciphertext,
        level: usize,
        scale: f64,
    ) -> Result<Ciphertext, CkksError> {
        if same_scale(hi.scale, scale) {
            return self.drop_level(hi, level);
        }
        let dropped = self.drop_level(hi, level + 1)?;
        let k = (scale * self.params.q()[level + 1] as f64 / hi.scale).round();
        if !(k >= 1.0 && k.is_finite()) {
            return Err(CkksError::ScaleMismatch {
                op,
                a_log2: hi.scale.log2(),
                b_log2: scale.log2(),
            });
        }
        self.rescale(&self.mul_integer_scaled(&dropped, k))
    }

    /// The operands of a linear operation at one level and (up to a relative
    /// max(2^-32, 1/(2K))) one scale:
    /// - same level, same scale (within 2^-32): unchanged;
    /// - different levels: the higher one is dropped to the lower level, and
    ///   if the scales differ it is multiplied by the integer
    ///   K = round(s_low·q/s_high) at level+1 and rescaled;
    /// - same level, different scales: `a` is converted this way to b's scale
    ///   one level down and `b` is dropped one level (costs a level; an error
    ///   at level 0).
    ///
    /// The result of the operation takes the scale of the target (the lower
    /// operand, or `b`); the converted operand's actual scale is recorded
    /// exactly and differs from it by the relative amount above.
    pub fn align<'a>(
        &self,
        op: &'static str,
        a: &'a Ciphertext,
        b: &'a Ciphertext,
    ) -> Result<(Cow<'a, Ciphertext>, Cow<'a, Ciphertext>), CkksError> {
        self.check(a)?;
        self.check(b)?;
        let (x, y) = if a.level == b.level {
            if same_scale(a.scale, b.scale) {
                return Ok((Cow::Borrowed(a), Cow::Borrowed(b)));
            } else if a.level == 0 {
                return Err(CkksError::ScaleMismatch {
                    op,
                    a_log2: a.scale.log2(),
                    b_log2: b.scale.log2(),
                });
            } else {
                let l = a.level - 1;
                let y = self.drop_level(b, l)?;
                (Cow::Owned(self.bring_to(op, a, l, b.scale)?), Cow::Owned(y))
            }
        } else if a.level > b.level {
            (
                Cow::Owned(self.bring_to(op, a, b.level, b.scale)?),
                Cow::Borrowed(b),
            )
        } else {
            (
                Cow::Borrowed(a),
                Cow::Owned(self.bring_to(op, b, a.level, a.scale)?),
            )
        };
        Ok((x, y))
    }

    /// Σ aᵢ·bᵢ: all operands are dropped to the lowest level; if every
    /// product has the same scale the tensors are summed, relinearized once
    /// and rescaled once; otherwise each product is relinearized and
    /// rescaled and the results added with alignment. Level − 1.
    pub fn dot<'a>(
        &self,
        a: &[&'a Ciphertext],
        b: &[&'a Ciphertext],
    ) -> Result<Ciphertext, CkksError> {
        if a.len() != b.len() || a.is_empty() {
            return Err(CkksError::DotLengths {
                a: a.len(),
                b: b.len(),
            });
        }
        let level = a.iter().chain(b).map(|c| c.level).min().unwrap_or(0);
        if level == 0 {
            return Err(CkksError::LevelExhausted { op: "dot", level });
        }
        // Operands above the lowest level are aligned to its level and to
        // the scale of an operand already there, as in `tensor`.
        let target = a
            .iter()
            .chain(b)
            .find(|c| c.level == level)
            .map_or(a[0].scale, |c| c.scale);
        let at = |c: &&'a Ciphertext| -> Result<Cow<'a, Ciphertext>, CkksError> {
            if c.level == level {
                Ok(Cow::Borrowed(*c))
            } else {
                self.bring_to("dot", c, level, target).map(Cow::Owned)
            }
        };
        let a: Vec<Cow<Ciphertext>> = a.iter().map(at).collect::<Result<_, _>>()?;
        let b: Vec<Cow<Ciphertext>> = b.iter().map(at).collect::<Result<_, _>>()?;
        let s0 = a[0].scale * b[0].scale;
        if a.iter()
            .zip(&b)
            .all(|(x, y)| same_scale(x.scale * y.scale, s0))
        {
            let mut acc: Option<TensorCiphertext> = None;
            for (x, y) in a.iter().zip(&b) {
                let t = self.tensor(x, y)?;
                match &mut acc {
                    None => acc = Some(t),
                    Some(s) => self.tensor_add_assign(s, &t),
                }
            }
            // a is non-empty, so the loop ran at least once.
            let acc = acc.ok_or(CkksError::DotLengths { a: 0, b: 0 })?;
            return self.relin_rescale(&acc);
        }
        let mut sum = self.mul_relin_rescale(&a[0], &b[0])?;
        for (x, y) in a.iter().zip(&b).skip(1) {
            sum = self.add(&sum, &self.mul_relin_rescale(x, y)?)?;
        }
        Ok(sum)
    }

    /// Σ cᵢ·ctᵢ for f64 constants. If the ciphertexts share level and scale
    /// s, each cᵢ is encoded as the integer round(cᵢ·s), the products are
    /// summed and rescaled once (one level, scale s²/q_ℓ as in `mul_const`;
    /// all-integer constants with |c| ≤ 2^20 use no level). Otherwise falls
    /// back to `mul_const` + `add`.
    pub fn dot_const(&self, cts: &[&Ciphertext], consts: &[f64]) -> Result<Ciphertext, CkksError> {
        if cts.len() != consts.len() || cts.is_empty() {
            return Err(CkksError::DotLengths {
                a: cts.len(),
                b: consts.len(),
            });
        }
        if let Some(index) = consts.iter().position(|c| !c.is_finite()) {
            return Err(CkksError::NonFinite { index });
        }
        let (l0, s0) = (cts[0].level, cts[0].scale);
        let uniform = cts.iter().all(|c| c.level == l0 && same_scale(c.scale, s0));
        let integers = consts
            .iter()
            .all(|c| c.fract() == 0.0 && c.abs() <= super::evaluator::EXACT_INTEGER_LIMIT);
        if !uniform || (!integers && l0 == 0) {
            let mut sum = self.mul_const(cts[0], consts[0])?;
            for (c, &k) in cts.iter().zip(consts).skip(1) {
                sum = self.add(&sum, &self.mul_const(c, k)?)?;
            }
            return Ok(sum);
        }
        let q = if integers { 1.0 } else { s0 };
        let m = self.params.q_moduli(l0);
        let mut acc: Option<Ciphertext> = None;
        for (c, &k) in cts.iter().zip(consts) {
            self.check(c)?;
            let t = self.mul_integer_scaled(c, (k * q).round());
            match &mut acc {
                None => acc = Some(t),
                Some(s) => {
                    s.c0.add_assign(&t.c0, m);
                    s.c1.add_assign(&t.c1, m);
                }
            }
        }
        let mut acc = acc.ok_or(CkksError::DotLengths { a: 0, b: 0 })?;
        acc.scale = s0 * q;
        if integers {
            Ok(acc)
        } else {
            self.rescale(&acc)
        }
    }
}
