//! Decryption, plain or with noise flooding against IND-CPA-D attacks
//! (Li–Micciancio): see docs/security.md for when flooding is required and
//! [`Flooding`] for how much noise it adds.

use super::ciphertext::{Ciphertext, Plaintext, TrimmedReply, check_fingerprint};
use super::encoder::decode_coeffs;
use super::error::CkksError;
use super::keys::SecretKey;
use super::params::Params;
use crate::math::par;
use crate::math::poly::{Coeff, RnsPoly, SecretPoly};
use crate::math::sampler::Sampler;
use std::sync::Arc;
use zeroize::Zeroize;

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
        decrypt_with(&self.params, &self.sk, ct)
    }

    /// Decrypts and decodes to N/2 values. Do NOT reveal the result to a
    /// party that also sees the ciphertext: use [`Decryptor::decrypt_flooded`].
    pub fn decrypt_decode<'a>(&self, ct: impl Into<Received<'a>>) -> Result<Vec<f64>, CkksError> {
        let ct = ct.into();
        ct.check(&self.params)?;
        // m + e with the exact error: zeroed after decoding.
        let coeff = ct.message(&self.params, &self.sk)?;
        Ok(decode_coeffs(&self.params, &coeff, ct.scale(), |_| 0.0))
    }

    /// Decrypts and decodes after flooding: Gaussian noise of standard
    /// deviation [`Flooding::coeff_std`]`(noise_std)`·scale is added to every
    /// coefficient of the message (see [`Flooding`] for the rule and its
    /// source), where `noise_std` estimates the standard deviation of each
    /// coefficient of `ct`'s error in decoded units (the noise tracker's
    /// high-probability bound gives it, `scalar::coefficient_std`). The
    /// output then hides the error, which is what an IND-CPA-D adversary
    /// exploits. Refused, never NaN: a non-finite or non-positive estimate,
    /// a rule that overflows, or a flooding noise per slot above
    /// [`Flooding::max_slot_std`].
    pub fn decrypt_flooded<'a>(
        &mut self,
        ct: impl Into<Received<'a>>,
        noise_std: f64,
        flooding: &Flooding,
    ) -> Result<Vec<f64>, CkksError> {
        let ct = ct.into();
        let sigma = flooding.checked_coeff_std(self.params.n(), noise_std)? * ct.scale();
        if !sigma.is_finite() {
            return Err(flooding.refusal(
                "the noise times the scale overflows",
                self.params.n(),
                noise_std,
            ));
        }
        // The noise does not depend on the ciphertext: drawn while the
        // decryption runs.
        let (params, sk, sampler) = (&self.params, &self.sk, &mut self.sampler);
        ct.check(params)?;
        let (coeff, mut noise) = par::join(
            || ct.message(params, sk),
            || {
                let mut noise = sampler.normals(params.n());
                noise.iter_mut().for_each(|x| *x *= sigma);
                noise
            },
        );
        let out = coeff.map(|c| decode_coeffs(params, &c, ct.scale(), |k| noise[k]));
        noise.zeroize();
        let out = out?;
        match out.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(CkksError::NonFinite { index }),
            None => Ok(out),
        }
    }
}

/// What [`Decryptor::decrypt_flooded`] reads: a ciphertext in NTT form, or
/// a trimmed reply as it arrived (its c0 added after the inverse transform
/// instead of transformed there and back).
#[derive(Clone, Copy, Debug)]
pub enum Received<'a> {
    /// Any ciphertext (any degree).
    Ciphertext(&'a Ciphertext),
    /// A relinearized reply read off its trimmed wire form.
    Trimmed(&'a TrimmedReply),
}

impl<'a> From<&'a Ciphertext> for Received<'a> {
    fn from(ct: &'a Ciphertext) -> Self {
        Received::Ciphertext(ct)
    }
}

impl<'a> From<&'a TrimmedReply> for Received<'a> {
    fn from(r: &'a TrimmedReply) -> Self {
        Received::Trimmed(r)
    }
}

impl Received<'_> {
    fn scale(&self) -> f64 {
        match self {
            Received::Ciphertext(ct) => ct.scale,
            Received::Trimmed(r) => r.scale,
        }
    }

    fn check(&self, params: &Params) -> Result<(), CkksError> {
        match self {
            Received::Ciphertext(ct) => check_decryptable(params, ct),
            Received::Trimmed(r) => check_fingerprint(params, r.fingerprint),
        }
    }

    /// m + e in coefficient form (zeroed when dropped).
    fn message(&self, params: &Params, sk: &SecretKey) -> Result<SecretPoly<Coeff>, CkksError> {
        match self {
            Received::Ciphertext(ct) => {
                let pt = decrypt_with(params, sk, ct)?;
                Ok(SecretPoly(pt.poly.into_coeff(params.q_plans(ct.level))))
            }
            Received::Trimmed(r) => {
                let plans = params.q_plans(r.level);
                let c1s = SecretPoly(RnsPoly::mul(&r.c1, &sk.ntt, plans));
                let mut m = SecretPoly(c1s.reveal().into_coeff(plans));
                m.add_assign(&r.c0, params.q_moduli(r.level));
                Ok(m)
            }
        }
    }
}

/// Why `ct` cannot be decrypted under `params`, if it cannot.
fn check_decryptable(params: &Params, ct: &Ciphertext) -> Result<(), CkksError> {
    check_fingerprint(params, ct.fingerprint)?;
    if ct.parts.is_empty() {
        return Err(CkksError::Degree {
            op: "decrypt",
            degree: 0,
        });
    }
    Ok(())
}

/// [`Decryptor::decrypt`]: m = (c2·s + c1)·s + c0 by Horner in s.
fn decrypt_with(params: &Params, sk: &SecretKey, ct: &Ciphertext) -> Result<Plaintext, CkksError> {
    check_decryptable(params, ct)?;
    let plans = params.q_plans(ct.level);
    let (top, rest) = ct.parts.split_last().ok_or(CkksError::Degree {
        op: "decrypt",
        degree: 0,
    })?;
    // Every partial sum holds a product with s: zeroed when dropped.
    let mut m: Option<SecretPoly<_>> = None;
    for p in rest.iter().rev() {
        let mut next = SecretPoly(RnsPoly::mul(m.as_deref().unwrap_or(top), &sk.ntt, plans));
        next.add_assign(p, params.q_moduli(ct.level));
        m = Some(next);
    }
    let m = m.map_or_else(|| top.clone(), SecretPoly::reveal);
    Ok(Plaintext {
        poly: m,
        level: ct.level,
        scale: ct.scale,
        fingerprint: ct.fingerprint,
    })
}

/// Statistical security of a flooded decryption by default, in bits: the
/// default `statisticalSecurity` of OpenFHE's NOISE_FLOODING_DECRYPT mode.
pub const DEFAULT_STAT_BITS: u32 = 30;

/// Flooded decryptions a secret key may serve by default (τ) before it is
/// replaced: 2^14, 2.7 minutes of a loop at 100 Hz that decrypts one reply
/// per sample (the flooding grows with √τ, and keys renew themselves in
/// the background).
pub const DEFAULT_DECRYPTION_BUDGET: u64 = 1 << 14;

/// Largest flooding noise per slot (decoded units) accepted by default:
/// beyond it the flooding would swamp values of size 1 to a few bits, and
/// the decryption is refused rather than returned.
pub const DEFAULT_MAX_FLOODING_STD: f64 = 1.0 / 1024.0;

/// How much noise a flooded decryption adds, after OpenFHE's
/// NOISE_FLOODING_DECRYPT design (`gen-cryptocontext-ckksrns-internal.h`:
/// log₂σ = s/2 + log₂√(12·numAdversarialQueries) + noiseEstimate, the
/// estimate being the standard deviation of the error coefficients of an
/// estimation run): every coefficient gets Gaussian noise of standard
/// deviation σ_f = √(12τ)·2^(s/2)·B, with B the error's coefficient
/// standard deviation, s the statistical security in bits and τ the
/// decryptions the key serves (Li, Micciancio, Schultz, Sorrell, CRYPTO
/// 2022, eprint 2022/816: the √τ accounts for an adversary averaging τ
/// decryptions, the 12 for the variance of a value uniform over its bound).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flooding {
    /// s: statistical security, bits (≥ 30 by default).
    pub stat_bits: u32,
    /// τ: decryptions per secret key before it must be replaced.
    pub budget: u64,
    /// The largest flooding noise per slot the caller accepts (its
    /// precision budget, decoded units): above it decryption is refused.
    pub max_slot_std: f64,
}

impl Default for Flooding {
    fn default() -> Self {
        Flooding {
            stat_bits: DEFAULT_STAT_BITS,
            budget: DEFAULT_DECRYPTION_BUDGET,
            max_slot_std: DEFAULT_MAX_FLOODING_STD,
        }
    }
}

impl Flooding {
    /// √(12τ)·2^(s/2): how many times the error's standard deviation the
    /// flooding's is (∞ when it overflows).
    pub fn factor(&self) -> f64 {
        (12.0 * self.budget as f64).sqrt() * (self.stat_bits as f64 / 2.0).exp2()
    }

    /// σ_f in decoded units for an error of coefficient standard deviation
    /// `noise_std` (decoded units).
    pub fn coeff_std(&self, noise_std: f64) -> f64 {
        self.factor() * noise_std
    }

    /// Standard deviation of the flooding in each (real) slot of a ring of
    /// degree `n`: σ_f·√(N/2), since a slot's real part sums N/2 squared
    /// unit roots' worth of coefficient noise.
    pub fn slot_std(&self, n: usize, noise_std: f64) -> f64 {
        self.coeff_std(noise_std) * (n as f64 / 2.0).sqrt()
    }

    /// σ_f (decoded units) if the rule gives a finite flooding within
    /// [`Flooding::max_slot_std`] for a finite positive `noise_std`.
    pub fn checked_coeff_std(&self, n: usize, noise_std: f64) -> Result<f64, CkksError> {
        if !(noise_std.is_finite() && noise_std > 0.0) {
            return Err(self.refusal(
                "the noise estimate is not finite and positive",
                n,
                noise_std,
            ));
        }
        if self.budget == 0 || !self.factor().is_finite() {
            return Err(self.refusal(
                "the budget is 0 or the factor √(12τ)·2^(s/2) overflows",
                n,
                noise_std,
            ));
        }
        let slot = self.slot_std(n, noise_std);
        if !(slot.is_finite() && slot <= self.max_slot_std) {
            return Err(self.refusal("the flooding would swamp the values", n, noise_std));
        }
        Ok(self.coeff_std(noise_std))
    }

    fn refusal(&self, reason: &'static str, n: usize, noise_std: f64) -> CkksError {
        CkksError::Flooding {
            reason,
            noise_std,
            stat_bits: self.stat_bits,
            budget: self.budget,
            slot_std: self.slot_std(n, noise_std),
            max_slot_std: self.max_slot_std,
        }
    }
}
