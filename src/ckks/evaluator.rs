//! Homomorphic operations on NTT-form ciphertexts with exact scale tracking
//! (see the module documentation of [`crate::ckks`] for the semantics).

use super::ciphertext::{Ciphertext, Plaintext, TensorCiphertext, check_fingerprint, check_scale};
use super::encoder::Encoder;
use super::error::CkksError;
use super::keys::{GaloisKey, GaloisKeys, RelinKey, permute};
use super::keyswitch::{self, key_switch, key_switch_ext, mod_down_rescale};
use super::params::Params;
use crate::math::poly::RnsPoly;

/// Largest |c| for which [`Evaluator::mul_const`] multiplies by the exact
/// integer c without consuming a level.
pub const EXACT_INTEGER_LIMIT: f64 = 1_048_576.0; // 2^20

/// Evaluates circuits on ciphertexts with the public evaluation keys: what
/// the cloud holds. Never panics; every fallible operation returns `Result`.
#[derive(Clone, Debug)]
pub struct Evaluator {
    pub(crate) params: Params,
    relin: Option<RelinKey>,
    galois: GaloisKeys,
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

    pub(crate) fn check(&self, ct: &Ciphertext) -> Result<(), CkksError> {
        check_fingerprint(&self.params, ct.fingerprint)
    }

    /// a + b, aligning levels and scales first (see [`Evaluator::align`]).
    pub fn add(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        let (x, y) = self.align("add", a, b)?;
        let mut x = x.into_owned();
        let m = self.params.q_moduli(x.level);
        x.c0.add_assign(&y.c0, m);
        x.c1.add_assign(&y.c1, m);
        // Operands at scales within the tolerance: the result is read at the
        // target scale (b's, or the lower operand's; see `align`).
        x.scale = y.scale;
        Ok(x)
    }

    /// a − b, aligning levels and scales first.
    pub fn sub(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        let (x, y) = self.align("sub", a, b)?;
        let mut x = x.into_owned();
        let m = self.params.q_moduli(x.level);
        x.c0.sub_assign(&y.c0, m);
        x.c1.sub_assign(&y.c1, m);
        // Operands at scales within the tolerance: the result is read at the
        // target scale (b's, or the lower operand's; see `align`).
        x.scale = y.scale;
        Ok(x)
    }

    /// −a.
    pub fn neg(&self, a: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let mut x = a.clone();
        let m = self.params.q_moduli(x.level);
        x.c0.neg_assign(m);
        x.c1.neg_assign(m);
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
            x.c0.sub_assign(&pt.poly, m)
        } else {
            x.c0.add_assign(&pt.poly, m)
        }
        Ok(x)
    }

    /// a + c in every slot: adds round(c·scale) to c0 (error ≤ 1/(2·scale)).
    pub fn add_const(&self, a: &Ciphertext, c: f64) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let pt = Encoder::new(&self.params).encode_constant(c, a.level, a.scale)?;
        let mut x = a.clone();
        x.c0.add_assign(&pt.poly, self.params.q_moduli(x.level));
        Ok(x)
    }

    /// a · k for an integer k given as an integral f64 of any size: exact,
    /// no level consumed, scale unchanged.
    fn mul_integer(&self, a: &Ciphertext, k: f64) -> Ciphertext {
        let mut x = a.clone();
        let moduli = self.params.q_moduli(x.level);
        let ks: Vec<_> = moduli.iter().map(|m| m.shoup(m.reduce_f64(k))).collect();
        x.c0.mul_scalar_assign(&ks, moduli);
        x.c1.mul_scalar_assign(&ks, moduli);
        x
    }

    /// a · c. An integer |c| ≤ 2^20 multiplies exactly without consuming a
    /// level. Any other c is encoded as the integer K = round(c·s) at the
    /// ciphertext's own scale s and the product rescaled: one level, scale
    /// s²/q_ℓ — the scale a ciphertext product of two operands at s gets, so
    /// constant and ciphertext products at one level add without alignment.
    /// Value error |c − K/s|·|x| ≤ |x|/(2s).
    pub fn mul_const(&self, a: &Ciphertext, c: f64) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        if !c.is_finite() {
            return Err(CkksError::NonFinite { index: 0 });
        }
        if c.fract() == 0.0 && c.abs() <= EXACT_INTEGER_LIMIT {
            return Ok(self.mul_integer(a, c));
        }
        if a.level == 0 {
            return Err(CkksError::LevelExhausted {
                op: "mul_const",
                level: 0,
            });
        }
        let mut x = self.mul_integer(a, (c * a.scale).round());
        x.scale = a.scale * a.scale;
        self.rescale(&x)
    }

    /// a · pt (scales multiply; no rescale). The plaintext must be at level ≥ a's.
    pub fn mul_plain(&self, a: &Ciphertext, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        self.plain_compatible("mul_plain", a, pt)?;
        let scale = a.scale * pt.scale;
        check_scale(&self.params, "mul_plain", scale, a.level)?;
        let plans = self.params.q_plans(a.level);
        Ok(Ciphertext {
            c0: RnsPoly::mul(&a.c0, &pt.poly, plans),
            c1: RnsPoly::mul(&a.c1, &pt.poly, plans),
            level: a.level,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// The degree-2 product (a0b0, a0b1 + a1b0, a1b1); the operand at the
    /// higher level is first aligned to the other's level and scale (see
    /// [`Evaluator::align`]). Scale = a.scale · b.scale.
    pub fn tensor(&self, a: &Ciphertext, b: &Ciphertext) -> Result<TensorCiphertext, CkksError> {
        self.check(a)?;
        self.check(b)?;
        // The higher operand is brought to the lower one's level *and scale*
        // (as additions do), so products at one level share one scale.
        let converted;
        let (a, b) = match a.level.cmp(&b.level) {
            std::cmp::Ordering::Greater => {
                converted = self.bring_to("mul", a, b.level, b.scale)?;
                (&converted, b)
            }
            std::cmp::Ordering::Less => {
                converted = self.bring_to("mul", b, a.level, a.scale)?;
                (a, &converted)
            }
            std::cmp::Ordering::Equal => (a, b),
        };
        let level = a.level;
        let scale = a.scale * b.scale;
        check_scale(&self.params, "mul", scale, level)?;
        let plans = self.params.q_plans(level);
        let mut d1 = RnsPoly::mul(&a.c0, &b.c1, plans);
        d1.mul_acc(&a.c1, &b.c0, plans);
        Ok(TensorCiphertext {
            d: [
                RnsPoly::mul(&a.c0, &b.c0, plans),
                d1,
                RnsPoly::mul(&a.c1, &b.c1, plans),
            ],
            level,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// Adds two tensors at the same level and scale (for sums of products).
    pub(crate) fn tensor_add_assign(&self, acc: &mut TensorCiphertext, t: &TensorCiphertext) {
        let m = self.params.q_moduli(acc.level);
        for (x, y) in acc.d.iter_mut().zip(&t.d) {
            x.add_assign(y, m);
        }
    }

    /// Switches the s² part back to s with the relinearization key.
    pub fn relinearize(&self, t: &TensorCiphertext) -> Result<Ciphertext, CkksError> {
        check_fingerprint(&self.params, t.fingerprint)?;
        let key = self.relin.as_ref().ok_or(CkksError::MissingRelinKey)?;
        let [k0, k1] = key_switch(&self.params, t.level, &t.d[2], &key.0);
        let m = self.params.q_moduli(t.level);
        let (mut c0, mut c1) = (t.d[0].clone(), t.d[1].clone());
        c0.add_assign(&k0, m);
        c1.add_assign(&k1, m);
        Ok(Ciphertext {
            c0,
            c1,
            level: t.level,
            scale: t.scale,
            fingerprint: t.fingerprint,
        })
    }

    /// a · b, relinearized, not rescaled (scale a.scale·b.scale).
    pub fn mul(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.relinearize(&self.tensor(a, b)?)
    }

    /// a · b, relinearized and rescaled: level − 1, scale a.scale·b.scale/q_ℓ.
    pub fn mul_relin_rescale(
        &self,
        a: &Ciphertext,
        b: &Ciphertext,
    ) -> Result<Ciphertext, CkksError> {
        let level = a.level.min(b.level);
        if level == 0 {
            return Err(CkksError::LevelExhausted {
                op: "mul_relin_rescale",
                level,
            });
        }
        self.relin_rescale(&self.tensor(a, b)?)
    }

    /// Relinearizes and rescales a tensor in one step: the key-switching
    /// sum over Q_ℓ ∪ P plus P·(d0, d1) is divided by q_ℓ·P with a single
    /// rounding (fused ModDown and rescale), saving the NTTs of a separate
    /// ModDown. Level − 1, scale / q_ℓ.
    pub(crate) fn relin_rescale(&self, t: &TensorCiphertext) -> Result<Ciphertext, CkksError> {
        check_fingerprint(&self.params, t.fingerprint)?;
        let key = self.relin.as_ref().ok_or(CkksError::MissingRelinKey)?;
        let l = t.level;
        let scale = self.rescaled_scale(t.scale, l)?;
        let lc = self.params.level(l);
        let m = self.params.q_moduli(l);
        let [mut a0, mut a1] = key_switch_ext(&self.params, l, &t.d[2], &key.0);
        a0.add_scaled_assign(&t.d[0], &lc.p_mod_q, m);
        a1.add_scaled_assign(&t.d[1], &lc.p_mod_q, m);
        let exhausted = CkksError::LevelExhausted {
            op: "rescale",
            level: l,
        };
        let c0 = mod_down_rescale(&self.params, l, a0).ok_or(exhausted.clone())?;
        let c1 = mod_down_rescale(&self.params, l, a1).ok_or(exhausted)?;
        Ok(Ciphertext {
            c0,
            c1,
            level: l - 1,
            scale,
            fingerprint: t.fingerprint,
        })
    }

    /// The scale after dividing by q_l, checked; `LevelExhausted` at level 0.
    fn rescaled_scale(&self, scale: f64, l: usize) -> Result<f64, CkksError> {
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
        let c0 = keyswitch::rescale(&self.params, l, a.c0.clone()).ok_or(exhausted.clone())?;
        let c1 = keyswitch::rescale(&self.params, l, a.c1.clone()).ok_or(exhausted)?;
        Ok(Ciphertext {
            c0,
            c1,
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
        let mut x = a.clone();
        x.c0.truncate(level + 1);
        x.c1.truncate(level + 1);
        x.level = level;
        Ok(x)
    }

    /// Left rotation by `step` slots (slot j receives slot j + step mod N/2);
    /// needs the Galois key for step mod N/2.
    pub fn rotate(&self, a: &Ciphertext, step: i64) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let r = step.rem_euclid(self.params.slots() as i64) as usize;
        if r == 0 {
            return Ok(a.clone());
        }
        let key = self
            .galois
            .rotations
            .get(&r)
            .ok_or(CkksError::MissingGaloisKey { step })?;
        Ok(self.apply_galois(a, key))
    }

    /// Complex conjugation of every slot (X → X^(2N−1)); on real data it
    /// only conjugates the noise.
    pub fn conjugate(&self, a: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        let key = self
            .galois
            .conjugation
            .as_ref()
            .ok_or(CkksError::MissingConjugationKey)?;
        Ok(self.apply_galois(a, key))
    }

    fn apply_galois(&self, a: &Ciphertext, key: &GaloisKey) -> Ciphertext {
        let mut c0 = permute(&a.c0, &key.permutation);
        let c1 = permute(&a.c1, &key.permutation);
        let [k0, k1] = key_switch(&self.params, a.level, &c1, &key.key);
        c0.add_assign(&k0, self.params.q_moduli(a.level));
        Ciphertext {
            c0,
            c1: k1,
            level: a.level,
            scale: a.scale,
            fingerprint: a.fingerprint,
        }
    }

    /// a with K-multiplied limbs and scale a.scale·K (K integral f64 ≥ 1).
    pub(crate) fn mul_integer_scaled(&self, a: &Ciphertext, k: f64) -> Ciphertext {
        let mut x = self.mul_integer(a, k);
        x.scale = a.scale * k;
        x
    }
}

/// Relative tolerance under which two scales count as equal: 2^-32. The
/// residual mismatch (in practice ~2^-41, from rounding an alignment
/// constant) is part of the value error, and `Bound` charges it.
pub const SCALE_TOLERANCE: f64 = 2.3283064365386963e-10; // 2^-32

/// Whether two scales are equal up to [`SCALE_TOLERANCE`].
pub fn same_scale(a: f64, b: f64) -> bool {
    (a - b).abs() <= SCALE_TOLERANCE * a.abs().max(b.abs())
}
