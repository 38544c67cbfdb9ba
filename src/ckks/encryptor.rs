//! Encryption: with the public key (anyone), or symmetrically with the
//! secret key into a compact [`SeededCiphertext`] (the plant).

use super::ciphertext::{Ciphertext, Plaintext, SeededCiphertext, check_fingerprint};
use super::encoder::Encoder;
use super::error::CkksError;
use super::keys::{PublicKey, SecretKey};
use super::keyswitch::mod_down;
use super::params::Params;
use crate::math::par;
use crate::math::poly::{Ntt, RnsPoly, SecretPoly};
use crate::math::sampler::{Sampler, uniform_from_seed};
use std::sync::Arc;
use zeroize::Zeroize;

fn os_sampler() -> Result<Sampler, CkksError> {
    Sampler::from_os_entropy().map_err(|e| CkksError::Entropy(e.to_string()))
}

/// Public-key encryption.
///
/// Encrypts zero at Q_ℓ·P as (u·b + e0, u·a + e1) with u ternary and e0, e1
/// Gaussian, divides by P (ModDown), then adds m. The division shrinks the
/// RLWE noise to rounding size (as SEAL does): the fresh error is
/// r0 + r1·s + (u·e + e0 + e1·s)/P with r0, r1 uniform in [−½, ½].
pub struct Encryptor {
    params: Params,
    pk: PublicKey,
    sampler: Sampler,
}

impl Encryptor {
    /// An encryptor seeded from OS entropy.
    pub fn new(params: &Params, pk: &PublicKey) -> Result<Self, CkksError> {
        check_fingerprint(params, pk.fingerprint)?;
        Ok(Encryptor {
            params: params.clone(),
            pk: pk.clone(),
            sampler: os_sampler()?,
        })
    }

    /// A deterministic encryptor: FOR TESTS AND REPRODUCIBLE RUNS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        pk: &PublicKey,
        seed: [u8; 32],
    ) -> Result<Self, CkksError> {
        check_fingerprint(params, pk.fingerprint)?;
        Ok(Encryptor {
            params: params.clone(),
            pk: pk.clone(),
            sampler: Sampler::from_seed_insecure(seed),
        })
    }

    /// Encrypts a plaintext at its level and scale.
    pub fn encrypt(&mut self, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        check_fingerprint(&self.params, pt.fingerprint)?;
        let (params, l) = (&self.params, pt.level);
        let lc = params.level(l);
        let n = params.n();
        let mut ternary = self.sampler.ternary(n);
        let u = SecretPoly(RnsPoly::from_small(&ternary, &lc.qp_moduli).into_ntt(&lc.qp_plans));
        ternary.zeroize();
        let mut out = [
            RnsPoly::<Ntt>::for_overwrite(n, lc.qp_moduli.len()),
            RnsPoly::<Ntt>::for_overwrite(n, lc.qp_moduli.len()),
        ];
        for (o, key) in out.iter_mut().zip([&self.pk.b, &self.pk.a]) {
            for k in 0..lc.qp_moduli.len() {
                lc.qp_plans[k].mul_into(o.limb_mut(k), u.limb(k), key.limb(params.qp_global(l, k)));
            }
        }
        let [o0, o1] = out;
        let (mut e0, mut e1) = (self.sampler.gaussian(n), self.sampler.gaussian(n));
        let mut c0 = mod_down(params, l, o0, Some(&e0));
        let c1 = mod_down(params, l, o1, Some(&e1));
        e0.zeroize();
        e1.zeroize();
        c0.add_assign(&pt.poly, params.q_moduli(l));
        Ok(Ciphertext {
            parts: vec![c0, c1],
            level: l,
            scale: pt.scale,
            fingerprint: pt.fingerprint,
        })
    }
}

/// Secret-key encryption: (−a·s + e + m, a) with a expanded from a fresh
/// 32-byte seed, so only (c0, seed) needs sending. The fresh error is e alone.
pub struct SymmetricEncryptor {
    params: Params,
    sk: Arc<SecretKey>,
    sampler: Sampler,
}

impl SymmetricEncryptor {
    /// An encryptor seeded from OS entropy.
    pub fn new(params: &Params, sk: Arc<SecretKey>) -> Result<Self, CkksError> {
        check_fingerprint(params, sk.fingerprint)?;
        Ok(SymmetricEncryptor {
            params: params.clone(),
            sk,
            sampler: os_sampler()?,
        })
    }

    /// A deterministic encryptor: FOR TESTS AND REPRODUCIBLE RUNS ONLY.
    pub fn from_seed_insecure(
        params: &Params,
        sk: Arc<SecretKey>,
        seed: [u8; 32],
    ) -> Result<Self, CkksError> {
        check_fingerprint(params, sk.fingerprint)?;
        Ok(SymmetricEncryptor {
            params: params.clone(),
            sk,
            sampler: Sampler::from_seed_insecure(seed),
        })
    }

    /// Encrypts into the compact seeded form.
    pub fn encrypt_seeded(&mut self, pt: &Plaintext) -> Result<SeededCiphertext, CkksError> {
        check_fingerprint(&self.params, pt.fingerprint)?;
        let (params, l) = (&self.params, pt.level);
        let seed = self.sampler.seed();
        let a = uniform_from_seed(&seed, params.q_moduli(l), params.n());
        let mut e = self.sampler.gaussian(params.n());
        let mut c0 = RnsPoly::from_small(&e, params.q_moduli(l)).into_ntt(params.q_plans(l));
        e.zeroize();
        c0.sub_assign(
            &SecretPoly(RnsPoly::mul(&a, &self.sk.ntt, params.q_plans(l))),
            params.q_moduli(l),
        );
        c0.add_assign(&pt.poly, params.q_moduli(l));
        Ok(SeededCiphertext {
            c0,
            seed,
            level: l,
            scale: pt.scale,
            fingerprint: pt.fingerprint,
        })
    }

    /// Encodes and encrypts `values` into the seeded form in one pass: the
    /// error is added to the message's integer coefficients, so one NTT
    /// per limb serves both (encoding, then `encrypt_seeded`, takes two).
    /// The same distribution as that pair.
    pub fn encrypt_values_seeded(
        &mut self,
        encoder: &Encoder,
        values: &[f64],
        level: usize,
        scale: f64,
    ) -> Result<SeededCiphertext, CkksError> {
        check_fingerprint(&self.params, encoder.params().fingerprint())?;
        let (params, sampler) = (&self.params, &mut self.sampler);
        // The error and the seed (drawn in this order) do not depend on
        // the values: drawn while they are encoded.
        let (coeffs, (mut e, seed)) = par::join(
            || encoder.encode_coefficients(values, level, scale),
            || (sampler.gaussian(params.n()), sampler.seed()),
        );
        let mut coeffs = match coeffs {
            Ok(c) => c,
            Err(err) => {
                e.zeroize();
                return Err(err);
            }
        };
        for (c, e) in coeffs.iter_mut().zip(&e) {
            // |c| < 2^62 and |e| ≤ 19: no overflow.
            *c += e;
        }
        e.zeroize();
        // a·s (a expanded from the seed) and the message's NTT are independent.
        let sk = &self.sk.ntt;
        let (a_s, mut c0) = par::join(
            || {
                let a = uniform_from_seed(&seed, params.q_moduli(level), params.n());
                SecretPoly(RnsPoly::mul(&a, sk, params.q_plans(level)))
            },
            || {
                RnsPoly::from_signed(&coeffs, params.q_moduli(level))
                    .into_ntt(params.q_plans(level))
            },
        );
        coeffs.zeroize();
        c0.sub_assign(&a_s, params.q_moduli(level));
        Ok(SeededCiphertext {
            c0,
            seed,
            level,
            scale,
            fingerprint: params.fingerprint(),
        })
    }

    /// Encrypts and expands to a full ciphertext.
    pub fn encrypt(&mut self, pt: &Plaintext) -> Result<Ciphertext, CkksError> {
        self.encrypt_seeded(pt)?.expand(&self.params)
    }
}
