//! Homomorphic operations on NTT-form ciphertexts with exact scale tracking
//! (see the module documentation of [`crate::ckks`] for the semantics).

use super::ciphertext::{Ciphertext, Plaintext, check_fingerprint, check_scale};
use super::encoder::Encoder;
use super::error::CkksError;
use super::keys::{GaloisKeys, RelinKey};
use super::keyswitch;
use super::params::Params;
use crate::math::modular::Modulus;
use crate::math::poly::{Ntt, RnsPoly};
use std::borrow::Cow;

/// Largest |c| for which [`Evaluator::mul_const`] multiplies by the exact
/// integer c without consuming a level.
pub const EXACT_INTEGER_LIMIT: f64 = 1_048_576.0; // 2^20

/// Evaluates circuits on ciphertexts with the public evaluation keys: what
/// the cloud holds. Never panics; every fallible operation returns `Result`.
#[derive(Clone, Debug)]
pub struct Evaluator {
    pub(crate) params: Params,
    pub(super) relin: Option<RelinKey>,
    pub(super) galois: GaloisKeys,
}

impl Evaluator {
    /// An evaluator with an optional relinearization key and Galois keys.
    pub fn new(
        params: &Params,
        relin: Option<RelinKey>,
        galois: GaloisKeys,
    ) -> Result<Self, CkksError> {
        if let Some(r) = &relin {
            check_fingerprint(params, r.0.fingerprint)?;
        }
        for k in galois.rotations.values().chain(galois.conjugation.as_ref()) {
            check_fingerprint(params, k.key.fingerprint)?;
        }
        Ok(Evaluator {
            params: params.clone(),
            relin,
            galois,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The keys this evaluator holds, in the form a plant ships them to a
    /// cloud (the session setup of a network deployment).
    pub fn evaluation_keys(&self) -> crate::ckks::EvaluationKeys {
        crate::ckks::EvaluationKeys {
            relin: self.relin.clone(),
            galois: self.galois.clone(),
        }
    }

    pub(crate) fn check(&self, ct: &Ciphertext) -> Result<(), CkksError> {
        check_fingerprint(&self.params, ct.fingerprint)
    }

    /// `check`, and degree 1 (operations that key-switch c1).
    pub(super) fn check_linear(&self, op: &'static str, ct: &Ciphertext) -> Result<(), CkksError> {
        self.check(ct)?;
        match ct.degree() {
            1 => Ok(()),
            degree => Err(CkksError::Degree { op, degree }),
        }
    }

    /// a + b, aligning levels and scales first (see [`Evaluator::align`]).
    pub fn add(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.combine("add", a, b, Sum::Add)
    }

    /// a − b, aligning levels and scales first.
    pub fn sub(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.combine("sub", a, b, Sum::Sub)
    }

    /// a += b in place when no alignment is needed (same level and scale),
    /// else as [`Evaluator::add`].
    pub fn add_assign(&self, a: &mut Ciphertext, b: &Ciphertext) -> Result<(), CkksError> {
        self.combine_assign("add", a, b, Sum::Add)
    }

    /// a −= b in place when no alignment is needed, else as [`Evaluator::sub`].
    pub fn sub_assign(&self, a: &mut Ciphertext, b: &Ciphertext) -> Result<(), CkksError> {
        self.combine_assign("sub", a, b, Sum::Sub)
    }

    fn combine_assign(
        &self,
        op: &'static str,
        a: &mut Ciphertext,
        b: &Ciphertext,
        sum: Sum,
    ) -> Result<(), CkksError> {
        self.check(a)?;
        self.check(b)?;
        if a.level == b.level && same_scale(a.scale, b.scale) && a.parts.len() >= b.parts.len() {
            let m = self.params.q_moduli(a.level);
            for (xp, yp) in a.parts.iter_mut().zip(&b.parts) {
                sum.assign(xp, yp, m);
            }
            a.scale = b.scale;
            return Ok(());
        }
        *a = self.combine(op, a, b, sum)?;
        Ok(())
    }

    /// a ∘ b part by part after alignment, in one pass over each part: in
    /// place into an operand the alignment produced, else into new parts.
    /// Parts only one operand has count as 0 in the other.
    fn combine(
        &self,
        op: &'static str,
        a: &Ciphertext,
        b: &Ciphertext,
        sum: Sum,
    ) -> Result<Ciphertext, CkksError> {
        let (x, y) = self.align(op, a, b)?;
        let m = self.params.q_moduli(x.level);
        let mut parts = match x {
            Cow::Owned(x) => {
                let mut parts = x.parts;
                for (xp, yp) in parts.iter_mut().zip(&y.parts) {
                    sum.assign(xp, yp, m);
                }
                parts
            }
            Cow::Borrowed(x) => {
                let mut parts: Vec<_> = x
                    .parts
                    .iter()
                    .zip(&y.parts)
                    .map(|(xp, yp)| sum.map(xp, yp, m))
                    .collect();
                parts.extend(x.parts.iter().skip(y.parts.len()).cloned());
                parts
            }
        };
        // Parts only y has: 0 ∘ y.
        for yp in &y.parts[parts.len().min(y.parts.len())..] {
            let mut p = yp.clone();
            if let Sum::Sub = sum {
                p.neg_assign(m);
            }
            parts.push(p);
        }
        // Operands at scales within the tolerance: the result is read at the
        // target scale (b's, or the lower operand's; see `align`).
        Ok(Ciphertext {
            parts,
            level: y.level,
            scale: y.scale,
            fingerprint: y.fingerprint,
        })
    }

    /// −a.
    pub fn neg(&self, a: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let mut x = a.clone();
        let m = self.params.q_moduli(x.level);
        x.parts.iter_mut().for_each(|p| p.neg_assign(m));
        Ok(x)
    }

    fn plain_compatible(
        &self,
        op: &'static str,
        a: &Ciphertext,
        pt: &Plaintext,
    ) -> Result<(), CkksError> {
        self.check(a)?;
        check_fingerprint(&self.params, pt.fingerprint)?;
        if pt.level < a.level {
            return Err(CkksError::LevelExhausted {
                op,
                level: pt.level,
            });
        }
        Ok(())
    }

    /// a + pt; the plaintext must be at level ≥ a's and at the same scale
    /// (encode it at `a.level()` and `a.scale()`).
    pub fn add_plain(&self, a: &Ciphertext, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        self.plain_op("add_plain", a, pt, false)
    }

    /// a − pt; same requirements as [`Evaluator::add_plain`].
    pub fn sub_plain(&self, a: &Ciphertext, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        self.plain_op("sub_plain", a, pt, true)
    }

    fn plain_op(
        &self,
        op: &'static str,
        a: &Ciphertext,
        pt: &Plaintext,
        negate: bool,
    ) -> Result<Ciphertext, CkksError> {
        self.plain_compatible(op, a, pt)?;
        if !same_scale(a.scale, pt.scale) {
            return Err(CkksError::ScaleMismatch {
                op,
                a_log2: a.scale.log2(),
                b_log2: pt.scale.log2(),
            });
        }
        let mut x = a.clone();
        let m = self.params.q_moduli(x.level);
        if negate {
            x.parts[0].sub_assign(&pt.poly, m)
        } else {
            x.parts[0].add_assign(&pt.poly, m)
        }
        Ok(x)
    }

    /// a + c in every slot: adds round(c·scale) to c0 (error ≤ 1/(2·scale)).
    pub fn add_const(&self, a: &Ciphertext, c: f64) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let pt = Encoder::new(&self.params).encode_constant(c, a.level, a.scale)?;
        let mut x = a.clone();
        x.parts[0].add_assign(&pt.poly, self.params.q_moduli(x.level));
        Ok(x)
    }

    /// a · k for an integer k given as an integral f64 of any size: exact,
    /// no level consumed, scale unchanged.
    fn mul_integer(&self, a: &Ciphertext, k: f64) -> Ciphertext {
        let moduli = self.params.q_moduli(a.level);
        let ks: Vec<_> = moduli.iter().map(|m| m.shoup(m.reduce_f64(k))).collect();
        Ciphertext {
            parts: a.parts.iter().map(|p| p.mul_scalar(&ks, moduli)).collect(),
            ..*a
        }
    }

    /// a · c. An integer |c| ≤ 2^20 multiplies exactly without consuming a
    /// level. Any other c is encoded as the integer K = round(c·s) at the
    /// ciphertext's own scale s and the product rescaled: one level, scale
    /// s²/q_ℓ — the scale a ciphertext product of two operands at s gets, so
    /// constant and ciphertext products at one level add without alignment.
    /// Value error |c − K/s|·|x| ≤ |x|/(2s).
    pub fn mul_const(&self, a: &Ciphertext, c: f64) -> Result<Ciphertext, CkksError> {
        if is_exact_integer(c) || !c.is_finite() {
            return self.mul_const_unrescaled(a, c);
        }
        if a.level == 0 {
            return Err(CkksError::LevelExhausted {
                op: "mul_const",
                level: 0,
            });
        }
        self.rescale(&self.mul_const_unrescaled(a, c)?)
    }

    /// a · c before the rescale [`Evaluator::mul_const`] would do: an
    /// integer |c| ≤ 2^20 exactly (scale unchanged), any other c as
    /// K = round(c·s) at scale s² — for lazy rescaling, where the rescale
    /// waits until the value is multiplied again.
    pub fn mul_const_unrescaled(&self, a: &Ciphertext, c: f64) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        if !c.is_finite() {
            return Err(CkksError::NonFinite { index: 0 });
        }
        if is_exact_integer(c) {
            return Ok(self.mul_integer(a, c));
        }
        let scale = a.scale * a.scale;
        check_scale(&self.params, "mul_const", scale, a.level)?;
        let mut x = self.mul_integer(a, (c * a.scale).round());
        x.scale = scale;
        Ok(x)
    }

    /// a · pt (scales multiply; no rescale). The plaintext must be at level ≥ a's.
    pub fn mul_plain(&self, a: &Ciphertext, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        self.plain_compatible("mul_plain", a, pt)?;
        let scale = a.scale * pt.scale;
        check_scale(&self.params, "mul_plain", scale, a.level)?;
        let plans = self.params.q_plans(a.level);
        Ok(Ciphertext {
            parts: a
                .parts
                .iter()
                .map(|p| RnsPoly::mul(p, &pt.poly, plans))
                .collect(),
            level: a.level,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// The scale after dividing by q_l, checked; `LevelExhausted` at level 0.
    pub(super) fn rescaled_scale(&self, scale: f64, l: usize) -> Result<f64, CkksError> {
        if l == 0 {
            return Err(CkksError::LevelExhausted {
                op: "rescale",
                level: 0,
            });
        }
        let scale = scale / self.params.q()[l] as f64;
        check_scale(&self.params, "rescale", scale, l - 1)?;
        Ok(scale)
    }

    /// Divides by the last prime q_ℓ with rounding: level − 1, scale / q_ℓ.
    pub fn rescale(&self, a: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let l = a.level;
        let scale = self.rescaled_scale(a.scale, l)?;
        let exhausted = CkksError::LevelExhausted {
            op: "rescale",
            level: l,
        };
        let parts = a
            .parts
            .iter()
            .map(|p| keyswitch::rescale(&self.params, l, p.clone()).ok_or(exhausted.clone()))
            .collect::<Result<_, _>>()?;
        Ok(Ciphertext {
            parts,
            level: l - 1,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// Drops limbs down to `level` (no rounding, scale unchanged).
    pub fn drop_level(&self, a: &Ciphertext, level: usize) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        if level > a.level {
            return Err(CkksError::NoSuchLevel {
                level,
                max: a.level,
            });
        }
        Ok(Ciphertext {
            parts: a.parts.iter().map(|p| p.prefix(level + 1)).collect(),
            level,
            scale: a.scale,
            fingerprint: a.fingerprint,
        })
    }

    /// `a` dropped to the lowest level whose modulus still holds values of
    /// magnitude below 2^`magnitude_bits` at a's scale (Q_ℓ/2 above
    /// scale·2^bits): what a ciphertext headed for decryption needs, with
    /// fewer limbs to send and to decrypt. The caller vouches for the
    /// magnitude (e.g. from a `Bound` dry run); a value beyond it would wrap.
    /// `a` itself (no copy) when no level can go.
    pub fn drop_to_fit<'a>(
        &self,
        a: &'a Ciphertext,
        magnitude_bits: f64,
    ) -> Result<Cow<'a, Ciphertext>, CkksError> {
        let level = self.fitting_level(a.level, a.scale, magnitude_bits);
        if level == a.level {
            self.check(a)?;
            return Ok(Cow::Borrowed(a));
        }
        self.drop_level(a, level).map(Cow::Owned)
    }

    /// The level [`Evaluator::drop_to_fit`] drops a ciphertext at `level`
    /// and `scale` to: the lowest that holds values of `magnitude_bits` bits.
    pub fn fitting_level(&self, level: usize, scale: f64, magnitude_bits: f64) -> usize {
        let need = scale.log2() + magnitude_bits + 1.0;
        (0..=level)
            .find(|&l| self.params.log_q_at(l) >= need)
            .unwrap_or(level)
    }

    /// a with K-multiplied limbs and scale a.scale·K (K integral f64 ≥ 1).
    pub(crate) fn mul_integer_scaled(&self, a: &Ciphertext, k: f64) -> Ciphertext {
        let mut x = self.mul_integer(a, k);
        x.scale = a.scale * k;
        x
    }
}

/// Whether `c` multiplies exactly as an integer, without a level.
pub fn is_exact_integer(c: f64) -> bool {
    c.fract() == 0.0 && c.abs() <= EXACT_INTEGER_LIMIT
}

/// Relative tolerance under which two scales count as equal: 2^-32. The
/// residual mismatch (in practice ~2^-41, from rounding an alignment
/// constant) is part of the value error, and `Bound` charges it.
pub const SCALE_TOLERANCE: f64 = 2.3283064365386963e-10; // 2^-32

/// Whether two scales are equal up to [`SCALE_TOLERANCE`].
pub fn same_scale(a: f64, b: f64) -> bool {
    (a - b).abs() <= SCALE_TOLERANCE * a.abs().max(b.abs())
}

/// Which of the two linear combinations of parts [`Evaluator::combine`] forms.
#[derive(Clone, Copy)]
enum Sum {
    Add,
    Sub,
}

impl Sum {
    fn assign(self, x: &mut RnsPoly<Ntt>, y: &RnsPoly<Ntt>, m: &[Modulus]) {
        match self {
            Sum::Add => x.add_assign(y, m),
            Sum::Sub => x.sub_assign(y, m),
        }
    }

    fn map(self, x: &RnsPoly<Ntt>, y: &RnsPoly<Ntt>, m: &[Modulus]) -> RnsPoly<Ntt> {
        match self {
            Sum::Add => RnsPoly::zip_map(x, y, m, |m, a, b| m.add(a, b)),
            Sum::Sub => RnsPoly::zip_map(x, y, m, |m, a, b| m.sub(a, b)),
        }
    }
}
