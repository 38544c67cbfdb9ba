//! Rotations and conjugation: a key switch of c1 (to σ⁻¹(s), see
//! [`GaloisKey`]) and the Galois automorphism σ on the NTT vectors (a fixed
//! permutation), applied in ModDown's last pass.

use super::ciphertext::Ciphertext;
use super::error::CkksError;
use super::evaluator::Evaluator;
use super::keys::GaloisKey;
use super::keyswitch::key_switch_permuted;

impl Evaluator {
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
