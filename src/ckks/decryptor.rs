//! Decryption, plain or with noise flooding against IND-CPA-D attacks
//! (Li–Micciancio): see docs/security.md for when flooding is required.

use super::ciphertext::{Ciphertext, Plaintext, check_fingerprint};
use super::encoder::decode_coeffs;
use super::error::CkksError;
use super::keys::SecretKey;
use super::params::Params;
use crate::math::poly::RnsPoly;
use crate::math::sampler::Sampler;
use std::sync::Arc;

/// Decrypts with the secret key.
pub struct Decryptor {
    params: Params,
    sk: Arc<SecretKey>,
    sampler: Sampler,
}

impl Decryptor {
    /// A decryptor (its CSPRNG, for flooding, is seeded from OS entropy).
    pub fn new(params: &Params, sk: Arc<SecretKey>) -> Result<Self, CkksError> {
        check_fingerprint(params, sk.fingerprint)?;
        let sampler = Sampler::from_os_entropy().map_err(|e| CkksError::Entropy(e.to_string()))?;
        Ok(Decryptor {
            params: params.clone(),
            sk,
            sampler,
        })
    }

    /// A decryptor with deterministic flooding noise: FOR TESTS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        sk: Arc<SecretKey>,
        seed: [u8; 32],
    ) -> Result<Self, CkksError> {
        check_fingerprint(params, sk.fingerprint)?;
        Ok(Decryptor {
            params: params.clone(),
            sk,
            sampler: Sampler::from_seed_insecure(seed),
        })
    }

    /// The plaintext c0 + c1·s (same level and scale).
    pub fn decrypt(&self, ct: &Ciphertext) -> Result<Plaintext, CkksError> {
        check_fingerprint(&self.params, ct.fingerprint)?;
        let plans = self.params.q_plans(ct.level);
        // Horner in s: m = (c2·s + c1)·s + c0.
        let (top, rest) = ct.parts.split_last().ok_or(CkksError::Degree {
            op: "decrypt",
            degree: 0,
        })?;
        let mut m: Option<RnsPoly<_>> = None;
        for p in rest.iter().rev() {
            let mut next = RnsPoly::mul(m.as_ref().unwrap_or(top), &self.sk.ntt, plans);
            next.add_assign(p, self.params.q_moduli(ct.level));
            m = Some(next);
        }
        let m = m.unwrap_or_else(|| top.clone());
        Ok(Plaintext {
            poly: m,
            level: ct.level,
            scale: ct.scale,
            fingerprint: ct.fingerprint,
        })
    }

    /// Decrypts and decodes to N/2 values. Do NOT reveal the result to a
    /// party that also sees the ciphertext: use [`Decryptor::decrypt_flooded`].
    pub fn decrypt_decode(&self, ct: &Ciphertext) -> Result<Vec<f64>, CkksError> {
        let pt = self.decrypt(ct)?;
        let coeff = pt.poly.into_coeff(self.params.q_plans(ct.level));
        Ok(decode_coeffs(&self.params, &coeff, ct.scale, |_| 0.0))
    }

    /// Decrypts and decodes after adding Gaussian noise to every coefficient
    /// of the message, of standard deviation σ_f = 2^(stat_bits/2) · B · scale
    /// where `error_bound` B bounds the slot error of `ct` in decoded units
    /// (so B·scale bounds every coefficient of the error). The output is then
    /// statistically close to one that does not depend on the actual error,
    /// which is what an IND-CPA-D adversary exploits. Each slot receives
    /// noise of standard deviation ≈ 2^(stat_bits/2)·B·√(N/2): plan the scale
    /// for that loss.
    pub fn decrypt_flooded(
        &mut self,
        ct: &Ciphertext,
        error_bound: f64,
        stat_bits: u32,
    ) -> Result<Vec<f64>, CkksError> {
        if !(error_bound.is_finite() && error_bound > 0.0) {
            return Err(CkksError::NonFinite { index: 0 });
        }
        let pt = self.decrypt(ct)?;
        let coeff: RnsPoly<_> = pt.poly.into_coeff(self.params.q_plans(ct.level));
        let sigma = 2f64.powf(stat_bits as f64 / 2.0) * error_bound * ct.scale;
        let sampler = &mut self.sampler;
        Ok(decode_coeffs(&self.params, &coeff, ct.scale, |_| {
            sigma * sampler.normal()
        }))
    }
}
