//! Rotations and conjugation: a Galois automorphism on the NTT vectors
//! (a fixed permutation) and a key switch of the permuted c1.

use super::ciphertext::Ciphertext;
use super::error::CkksError;
use super::evaluator::Evaluator;
use super::keys::GaloisKey;
use super::keyswitch::key_switch;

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
        let sigma = &key.automorphism;
        let c1 = sigma.apply(&a.parts[1]);
        let [mut k0, k1] = key_switch(&self.params, a.level, &c1, &key.key);
        sigma.add_apply_assign(&mut k0, &a.parts[0], self.params.q_moduli(a.level));
        Ciphertext {
            parts: vec![k0, k1],
            level: a.level,
            scale: a.scale,
            fingerprint: a.fingerprint,
        }
    }
}
