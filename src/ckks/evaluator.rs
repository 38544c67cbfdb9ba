//! Homomorphic operations on NTT-form ciphertexts with exact scale tracking
//! (see the module documentation of [`crate::ckks`] for the semantics).

use super::ciphertext::{Ciphertext, MAX_PARTS, Plaintext, check_fingerprint, check_scale};
use super::encoder::Encoder;
use super::error::CkksError;
use super::keys::{GaloisKey, GaloisKeys, RelinKey, add_permuted, permute};
use super::keyswitch::{self, key_switch, key_switch_ext, mod_down_rescale};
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

    /// `check`, and degree 1 (operations that key-switch c1).
    fn check_linear(&self, op: &'static str, ct: &Ciphertext) -> Result<(), CkksError> {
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

    /// The tensor product of a and b: part k = Σ_{i+j=k} a_i·b_j, of degree
    /// deg a + deg b ≤ 3 (two relinearized ciphertexts give degree 2; a
    /// pending product times a relinearized one degree 3, for decryption
    /// only). The operand at the higher level is first aligned to the
    /// other's level and scale (see [`Evaluator::align`]). Scale = a.scale · b.scale.
    pub fn tensor(&self, a: &Ciphertext, b: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(a)?;
        self.check(b)?;
        let degree = a.degree() + b.degree();
        if degree >= MAX_PARTS {
            return Err(CkksError::Degree { op: "mul", degree });
        }
        // The higher operand is brought to the lower one's level *and scale*
        // (as additions do), so the products at one level share one scale.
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
        let parts = (0..=degree)
            .map(|k| {
                let terms: Vec<_> = (0..=k)
                    .filter_map(|i| Some((a.parts.get(i)?, b.parts.get(k - i)?)))
                    .collect();
                RnsPoly::dot(&terms, plans)
            })
            .collect();
        Ok(Ciphertext {
            parts,
            level,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// Switches the s² part back to s with the relinearization key
    /// (degree 1 is returned as is). The key's digits are sized for a
    /// tensor at a product's scale (≈ Δ²): one already rescaled to ≈ Δ gets
    /// an error ≈ N·σ·Q_j/(P·Δ) in decoded units (docs/noise.md), so settle
    /// products before rescaling them ([`Evaluator::relin_rescale`]).
    pub fn relinearize(&self, t: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(t)?;
        let (d0, d1, d2) = match &t.parts[..] {
            [_, _] => return Ok(t.clone()),
            [d0, d1, d2] => (d0, d1, d2),
            _ => {
                return Err(CkksError::Degree {
                    op: "relinearize",
                    degree: t.degree(),
                });
            }
        };
        let key = self.relin.as_ref().ok_or(CkksError::MissingRelinKey)?;
        let [k0, k1] = key_switch(&self.params, t.level, d2, &key.0);
        let m = self.params.q_moduli(t.level);
        let (mut c0, mut c1) = (d0.clone(), d1.clone());
        c0.add_assign(&k0, m);
        c1.add_assign(&k1, m);
        Ok(Ciphertext {
            parts: vec![c0, c1],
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

    /// Relinearizes and rescales in one step: the key-switching sum over
    /// Q_ℓ ∪ P plus P·(d0, d1) is divided by q_ℓ·P with a single rounding
    /// (fused ModDown and rescale), saving the NTTs of a separate ModDown.
    /// A degree-1 ciphertext is only rescaled. Level − 1, scale / q_ℓ.
    pub fn relin_rescale(&self, t: &Ciphertext) -> Result<Ciphertext, CkksError> {
        self.check(t)?;
        let (d0, d1, d2) = match &t.parts[..] {
            [_, _] => return self.rescale(t),
            [d0, d1, d2] => (d0, d1, d2),
            _ => {
                return Err(CkksError::Degree {
                    op: "relinearize",
                    degree: t.degree(),
                });
            }
        };
        let key = self.relin.as_ref().ok_or(CkksError::MissingRelinKey)?;
        let l = t.level;
        let scale = self.rescaled_scale(t.scale, l)?;
        let lc = self.params.level(l);
        let m = self.params.q_moduli(l);
        let [mut a0, mut a1] = key_switch_ext(&self.params, l, d2, &key.0);
        a0.add_scaled_assign(d0, &lc.p_mod_q, m);
        a1.add_scaled_assign(d1, &lc.p_mod_q, m);
        let exhausted = CkksError::LevelExhausted {
            op: "rescale",
            level: l,
        };
        let c0 = mod_down_rescale(&self.params, l, a0).ok_or(exhausted.clone())?;
        let c1 = mod_down_rescale(&self.params, l, a1).ok_or(exhausted)?;
        Ok(Ciphertext {
            parts: vec![c0, c1],
            level: l - 1,
            scale,
            fingerprint: t.fingerprint,
        })
    }

    /// Whether `scale` is a product's (≥ Δ^1.5 for the default scale Δ):
    /// what a lazy rescale leaves for later.
    pub fn is_product_scale(&self, scale: f64) -> bool {
        scale >= self.params.default_scale().powf(1.5)
    }

    /// Whether [`Evaluator::settle`] would change `a`.
    pub fn needs_settling(&self, a: &Ciphertext) -> bool {
        a.degree() >= 2 || self.is_product_scale(a.scale)
    }

    /// `a` ready to be a factor of a product: a degree-2 tensor is
    /// relinearized, a value at a product's scale rescaled (both at once
    /// when both hold: the fused step). What lazy products defer.
    pub fn settle(&self, a: &Ciphertext) -> Result<Ciphertext, CkksError> {
        match (a.degree() >= 2, self.is_product_scale(a.scale)) {
            (_, true) => self.relin_rescale(a),
            (true, false) => self.relinearize(a),
            (false, false) => {
                self.check(a)?;
                Ok(a.clone())
            }
        }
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
        let need = a.scale.log2() + magnitude_bits + 1.0;
        let level = (0..=a.level)
            .find(|&l| self.params.log_q_at(l) >= need)
            .unwrap_or(a.level);
        if level == a.level {
            self.check(a)?;
            return Ok(Cow::Borrowed(a));
        }
        self.drop_level(a, level).map(Cow::Owned)
    }

    /// Left rotation by `step` slots (slot j receives slot j + step mod N/2);
    /// needs the Galois key for step mod N/2.
    pub fn rotate(&self, a: &Ciphertext, step: i64) -> Result<Ciphertext, CkksError> {
        self.check_linear("rotate", a)?;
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
        self.check_linear("conjugate", a)?;
        let key = self
            .galois
            .conjugation
            .as_ref()
            .ok_or(CkksError::MissingConjugationKey)?;
        Ok(self.apply_galois(a, key))
    }

    fn apply_galois(&self, a: &Ciphertext, key: &GaloisKey) -> Ciphertext {
        let c1 = permute(&a.parts[1], &key.permutation);
        let [mut k0, k1] = key_switch(&self.params, a.level, &c1, &key.key);
        add_permuted(
            &mut k0,
            &a.parts[0],
            &key.permutation,
            self.params.q_moduli(a.level),
        );
        Ciphertext {
            parts: vec![k0, k1],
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
