//! Rotations and conjugation: a key switch of c1 (to σ⁻¹(s), see
//! [`GaloisKey`]) and the Galois automorphism σ on the NTT vectors (a fixed
//! permutation), applied in ModDown's last pass. [`Evaluator::rotate_many`]
//! decomposes c1 once for several rotations (hoisting).

use super::ciphertext::Ciphertext;
use super::error::CkksError;
use super::evaluator::Evaluator;
use super::keys::GaloisKey;
use super::keyswitch::{key_switch_permuted, key_switch_permuted_many};

impl Evaluator {
    /// Left rotation by `step` slots (slot j receives slot j + step mod N/2);
    /// needs the Galois key for step mod N/2.
    pub fn rotate(&self, a: &Ciphertext, step: i64) -> Result<Ciphertext, CkksError> {
        self.check_linear("rotate", a)?;
        Ok(match self.rotation_key(step)? {
            None => a.clone(),
            Some(key) => self.apply_galois(a, key),
        })
    }

    /// The Galois key for a rotation by `step`; `None` for a multiple of N/2
    /// (no rotation at all).
    fn rotation_key(&self, step: i64) -> Result<Option<&GaloisKey>, CkksError> {
        match step.rem_euclid(self.params.slots() as i64) as usize {
            0 => Ok(None),
            r => self
                .galois
                .rotations
                .get(&r)
                .map(Some)
                .ok_or(CkksError::MissingGaloisKey { step }),
        }
    }

    /// [`Evaluator::rotate`] by each of `steps`, in order, bit-identical to
    /// rotating one by one but with c1 decomposed (ModUp) once for all of
    /// them: the decomposition does not depend on σ, which is applied
    /// after the key switch. Fails, before any work, on the first step
    /// without a Galois key.
    pub fn rotate_many(&self, a: &Ciphertext, steps: &[i64]) -> Result<Vec<Ciphertext>, CkksError> {
        self.check_linear("rotate", a)?;
        let keys = steps
            .iter()
            .map(|&step| self.rotation_key(step))
            .collect::<Result<Vec<_>, _>>()?;
        let switching: Vec<_> = keys
            .iter()
            .flatten()
            .map(|k| (&k.key, &k.automorphism))
            .collect();
        let (p, l) = (&self.params, a.level);
        let mut switched =
            key_switch_permuted_many(p, l, &a.parts[1], &switching, &a.parts[0]).into_iter();
        Ok(keys
            .iter()
            .map(|key| match key {
                None => a.clone(),
                Some(_) => {
                    let [k0, k1] = switched.next().expect("one switch per key"); // built above
                    Ciphertext {
                        parts: vec![k0, k1],
                        level: a.level,
                        scale: a.scale,
                        fingerprint: a.fingerprint,
                    }
                }
            })
            .collect())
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
        // The key goes from s to σ⁻¹(s): (b0, b1) with b0 + b1·σ⁻¹(s) ≈
        // c1·s, so (σ(c0 + b0), σ(b1)) decrypts under s to σ(c0 + c1·s).
        // σ rides on ModDown's last pass.
        let (p, l, sigma) = (&self.params, a.level, &key.automorphism);
        let [k0, k1] = key_switch_permuted(p, l, &a.parts[1], &key.key, &a.parts[0], sigma);
        Ciphertext {
            parts: vec![k0, k1],
            level: a.level,
            scale: a.scale,
            fingerprint: a.fingerprint,
        }
    }
}
