//! Ciphertext products: the tensor of any degrees up to 3, relinearization,
//! the fused relinearize + rescale, and the lazy-product rule (`settle`).

use super::ciphertext::{Ciphertext, MAX_PARTS, check_scale};
use super::error::CkksError;
use super::evaluator::Evaluator;
use super::keys::RelinKey;
use super::keyswitch::{key_switch, key_switch_ext, key_switch_into_coeff, mod_down_rescale};
use super::trim::Trim;
use crate::math::poly::{Coeff, Ntt, RnsPoly};

impl Evaluator {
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
        let parts = self.tensor_parts(&[(a, b)], degree, level);
        Ok(Ciphertext {
            parts,
            level,
            scale,
            fingerprint: a.fingerprint,
        })
    }

    /// Parts 0..=degree of Σ over `pairs` of their tensors at `level`: part
    /// k = Σ Σ_{i+j=k} x_i·y_j, one multi-term dot product (one reduction
    /// per coefficient) per part.
    pub(super) fn tensor_parts(
        &self,
        pairs: &[(&Ciphertext, &Ciphertext)],
        degree: usize,
        level: usize,
    ) -> Vec<RnsPoly<Ntt>> {
        let plans = self.params.q_plans(level);
        (0..=degree)
            .map(|k| {
                let terms: Vec<_> = pairs
                    .iter()
                    .flat_map(|(x, y)| {
                        (0..=k).filter_map(|i| Some((x.parts.get(i)?, y.parts.get(k - i)?)))
                    })
                    .collect();
                RnsPoly::dot(&terms, plans)
            })
            .collect()
    }

    /// Switches the s² part back to s with the relinearization key
    /// (degree 1 is returned as is). The key's digits may be sized for a
    /// tensor at a product's scale (≈ Δ²): one already rescaled to ≈ Δ would
    /// get an error ≈ N·σ·Q_j/(P·Δ) in decoded units (docs/noise.md), so it
    /// is refused (`RelinearizeAfterRescale`) when a digit exceeds P; settle
    /// products before rescaling them ([`Evaluator::relin_rescale`]).
    pub fn relinearize(&self, t: &Ciphertext) -> Result<Ciphertext, CkksError> {
        let (Some(key), [d0, d1, d2]) = (self.relin_key_for(t)?, &t.parts[..]) else {
            return Ok(t.clone());
        };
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

    /// Why [`Evaluator::relinearize`] would refuse `t`, if it would: every
    /// check it makes before its key switch (which cannot fail).
    pub fn check_relinearize(&self, t: &Ciphertext) -> Result<(), CkksError> {
        self.relin_key_for(t).map(|_| ())
    }

    /// The relinearization key `t` is switched with (`None` for a
    /// relinearized `t`), after every check of [`Evaluator::relinearize`].
    fn relin_key_for(&self, t: &Ciphertext) -> Result<Option<&RelinKey>, CkksError> {
        self.check(t)?;
        match t.degree() {
            1 => Ok(None),
            2 => {
                self.check_relin_scale(t)?;
                self.relin
                    .as_ref()
                    .map(Some)
                    .ok_or(CkksError::MissingRelinKey)
            }
            degree => Err(CkksError::Degree {
                op: "relinearize",
                degree,
            }),
        }
    }

    /// The trimmed wire form of `t` relinearized: the bytes of
    /// `relinearize(t)?.to_trimmed_bytes(params, trim)`, the key switch left
    /// in coefficient form for the writer (four transforms per part fewer:
    /// the ModDown's forward transforms and the writer's inverse ones). A
    /// relinearized `t` is written as it is.
    pub fn relinearize_trimmed(&self, t: &Ciphertext, trim: Trim) -> Result<Vec<u8>, CkksError> {
        let (Some(key), [d0, d1, d2]) = (self.relin_key_for(t)?, &t.parts[..]) else {
            return t.to_trimmed_bytes(&self.params, trim);
        };
        super::ciphertext::check_level(&self.params, t.level)?;
        let [c0, c1] = key_switch_into_coeff(&self.params, t.level, [d0, d1, d2], &key.0);
        let ready = |c: RnsPoly<Coeff>| move || c;
        let parts = [ready(c0), ready(c1)];
        super::wire::trimmed::trimmed_bytes(&self.params, t.level, t.scale, parts, trim)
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

    /// `Err(RelinearizeAfterRescale)` for a tensor below a product's scale
    /// when the relinearization key has digits above P.
    fn check_relin_scale(&self, t: &Ciphertext) -> Result<(), CkksError> {
        if self.is_product_scale(t.scale) || !self.params.relin_digits_exceed_special() {
            return Ok(());
        }
        Err(CkksError::RelinearizeAfterRescale {
            log2_scale: t.scale.log2(),
            min_log2: 1.5 * self.params.default_scale().log2(),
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
}
