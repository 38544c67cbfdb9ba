//! Automatic level and scale alignment for additions, and sums of products
//! (`dot`, `dot_const`) that relinearize and rescale once per sum.

use super::ciphertext::{Ciphertext, MAX_PARTS, check_scale};
use super::error::CkksError;
use super::evaluator::{Evaluator, is_exact_integer, same_scale};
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

    /// `x` multiplied by K = round(scale/x.scale) (an integer ≥ 2^31, so the
    /// recorded scale x.scale·K is within 2^-32 of `scale`): lifts a value to
    /// the scale of a product at its level without rescaling anything, e.g.
    /// a fresh value (Δ) to a product of two (Δ²).
    fn lift(&self, x: &Ciphertext, scale: f64) -> Ciphertext {
        self.mul_integer_scaled(x, (scale / x.scale).round())
    }

    /// The operands of a linear operation at one level and (up to a relative
    /// max(2^-32, 1/(2K))) one scale:
    /// - same level, same scale (within 2^-32): unchanged;
    /// - scales apart by a factor ≥ 2^31 (a product and a value not yet
    ///   multiplied): the higher-level operand is dropped to the other's
    ///   level and the smaller-scale one lifted by the integer K (see
    ///   `Evaluator::lift`) — no level is spent;
    /// - different levels otherwise: the higher one is dropped to the lower
    ///   level, and if the scales differ it is multiplied by the integer
    ///   K = round(s_low·q/s_high) at level+1 and rescaled;
    /// - same level, nearby but different scales: `a` is converted this way
    ///   to b's scale one level down and `b` is dropped one level (costs a
    ///   level; an error at level 0).
    ///
    /// The result of the operation takes the scale of the target (the lower
    /// operand, or `b`); the converted
    /// operand's actual scale is recorded exactly and differs from it by the
    /// relative amount above.
    pub fn align<'a>(
        &self,
        op: &'static str,
        a: &'a Ciphertext,
        b: &'a Ciphertext,
    ) -> Result<(Cow<'a, Ciphertext>, Cow<'a, Ciphertext>), CkksError> {
        self.check(a)?;
        self.check(b)?;
        if a.level == b.level && same_scale(a.scale, b.scale) {
            return Ok((Cow::Borrowed(a), Cow::Borrowed(b)));
        }
        if liftable(a.scale, b.scale) {
            // A product above a value not yet multiplied comes down to the
            // value's level at the scale a product there has (its square),
            // so that each level keeps one scale per kind.
            let (big, small) = if a.scale > b.scale { (a, b) } else { (b, a) };
            if big.level > small.level {
                let target = small.scale * small.scale.round();
                let big = self.bring_to(op, big, small.level, target)?;
                let small = self.lift(small, big.scale);
                return Ok(if a.scale > b.scale {
                    (Cow::Owned(big), Cow::Owned(small))
                } else {
                    (Cow::Owned(small), Cow::Owned(big))
                });
            }
            let level = a.level.min(b.level);
            let at = |c: &'a Ciphertext| -> Result<Cow<'a, Ciphertext>, CkksError> {
                if c.level == level {
                    Ok(Cow::Borrowed(c))
                } else {
                    self.drop_level(c, level).map(Cow::Owned)
                }
            };
            let (x, y) = (at(a)?, at(b)?);
            return Ok(if x.scale < y.scale {
                (Cow::Owned(self.lift(&x, y.scale)), y)
            } else {
                (x, Cow::Owned(self.lift(&y, a.scale)))
            });
        }
        // A product against a value at a nearby level but not liftable
        // (Δ < 2^31): rescale the product first.
        let (big, small) = if a.scale > b.scale { (a, b) } else { (b, a) };
        if big.scale >= 2.0 * small.scale {
            let settled = self.rescale(big)?;
            let (x, y) = if std::ptr::eq(big, a) {
                self.align(op, &settled, b)?
            } else {
                self.align(op, a, &settled)?
            };
            return Ok((Cow::Owned(x.into_owned()), Cow::Owned(y.into_owned())));
        }
        let (x, y) = if a.level == b.level {
            if a.level == 0 {
                return Err(CkksError::ScaleMismatch {
                    op,
                    a_log2: a.scale.log2(),
                    b_log2: b.scale.log2(),
                });
            }
            let l = a.level - 1;
            let y = self.drop_level(b, l)?;
            (Cow::Owned(self.bring_to(op, a, l, b.scale)?), Cow::Owned(y))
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

    /// Σ aᵢ·bᵢ as one degree-2 ciphertext, neither relinearized nor
    /// rescaled (each product at the lowest operand level, the sum aligned
    /// as additions are): for lazy relinearization and rescaling.
    pub fn dot_tensor<'a>(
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
        // Operands above the lowest level are aligned to its level and to
        // the scale of an operand already there, as in `tensor`.
        let target = a
            .iter()
            .chain(b)
            .find(|c| c.level == level)
            .map_or(a[0].scale, |c| c.scale);
        let at = |c: &'a Ciphertext| -> Result<Cow<'a, Ciphertext>, CkksError> {
            if c.level == level {
                Ok(Cow::Borrowed(c))
            } else {
                self.bring_to("dot", c, level, target).map(Cow::Owned)
            }
        };
        let pairs = a
            .iter()
            .zip(b)
            .map(|(x, y)| Ok((at(x)?, at(y)?)))
            .collect::<Result<Vec<_>, CkksError>>()?;
        // Products at one scale (the usual case) are summed inside the
        // tensor: part k = Σ over pairs of Σ_{i+j=k} x_i·y_j, one reduction
        // per coefficient and no intermediate tensors. Scales within the
        // tolerance are read at the largest, as `Bound` charges them.
        let scale = pairs
            .iter()
            .map(|(x, y)| x.scale * y.scale)
            .fold(0.0, f64::max);
        let degree = pairs
            .iter()
            .map(|(x, y)| x.degree() + y.degree())
            .max()
            .unwrap_or(2);
        if pairs
            .iter()
            .all(|(x, y)| same_scale(x.scale * y.scale, scale))
            && degree < MAX_PARTS
        {
            for (x, y) in &pairs {
                self.check(x)?;
                self.check(y)?;
            }
            check_scale(&self.params, "dot", scale, level)?;
            let pairs: Vec<_> = pairs.iter().map(|(x, y)| (&**x, &**y)).collect();
            let parts = self.tensor_parts(&pairs, degree, level);
            return Ok(Ciphertext {
                parts,
                level,
                scale,
                fingerprint: pairs[0].0.fingerprint,
            });
        }
        let mut acc: Option<Ciphertext> = None;
        for (x, y) in &pairs {
            let t = self.tensor(x, y)?;
            match &mut acc {
                None => acc = Some(t),
                Some(s) => self.add_assign(s, &t)?,
            }
        }
        // a is non-empty, so the loop ran at least once.
        acc.ok_or(CkksError::DotLengths { a: 0, b: 0 })
    }

    /// Σ aᵢ·bᵢ, relinearized and rescaled once: level − 1.
    pub fn dot(&self, a: &[&Ciphertext], b: &[&Ciphertext]) -> Result<Ciphertext, CkksError> {
        let level = a.iter().chain(b).map(|c| c.level).min().unwrap_or(0);
        if level == 0 && !a.is_empty() && a.len() == b.len() {
            return Err(CkksError::LevelExhausted { op: "dot", level });
        }
        self.relin_rescale(&self.dot_tensor(a, b)?)
    }

    /// Σ cᵢ·ctᵢ for f64 constants before any rescale: all-integer constants
    /// with |c| ≤ 2^20 exactly (scale unchanged); otherwise each cᵢ is
    /// encoded at its ciphertext's scale s as the integer round(cᵢ·s), so
    /// the terms are at s² and are summed (aligned as additions are).
    pub fn dot_const_unrescaled(
        &self,
        cts: &[&Ciphertext],
        consts: &[f64],
    ) -> Result<Ciphertext, CkksError> {
        if cts.len() != consts.len() || cts.is_empty() {
            return Err(CkksError::DotLengths {
                a: cts.len(),
                b: consts.len(),
            });
        }
        if let Some(index) = consts.iter().position(|c| !c.is_finite()) {
            return Err(CkksError::NonFinite { index });
        }
        let integers = consts.iter().all(|&c| is_exact_integer(c));
        let mut acc: Option<Ciphertext> = None;
        for (c, &k) in cts.iter().zip(consts) {
            self.check(c)?;
            let t = if integers {
                self.mul_const_unrescaled(c, k)?
            } else {
                let scale = c.scale * c.scale;
                check_scale(&self.params, "dot_const", scale, c.level)?;
                // c·k encoded as K = round(k·s) at scale s: the term is at s².
                let mut t = self.mul_integer_scaled(c, (k * c.scale).round());
                t.scale = scale;
                t
            };
            match &mut acc {
                None => acc = Some(t),
                Some(s) => self.add_assign(s, &t)?,
            }
        }
        // cts is non-empty, so the loop ran at least once.
        acc.ok_or(CkksError::DotLengths { a: 0, b: 0 })
    }

    /// Σ cᵢ·ctᵢ for f64 constants, rescaled once (one level, scale s²/q_ℓ as
    /// in `mul_const`); all-integer constants with |c| ≤ 2^20 use no level.
    pub fn dot_const(&self, cts: &[&Ciphertext], consts: &[f64]) -> Result<Ciphertext, CkksError> {
        let sum = self.dot_const_unrescaled(cts, consts)?;
        if consts.iter().all(|&c| is_exact_integer(c)) {
            return Ok(sum);
        }
        self.rescale(&sum)
    }
}

/// Whether scales a and b are far enough apart (≥ 2^31) to align by lifting.
fn liftable(a: f64, b: f64) -> bool {
    a.max(b) >= LIFT_RATIO * a.min(b)
}

/// Smallest scale ratio aligned by an integer lift: 1/(2K) ≤ 2^-32.
const LIFT_RATIO: f64 = 2147483648.0; // 2^31
