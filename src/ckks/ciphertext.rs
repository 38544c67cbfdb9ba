//! Plaintexts and ciphertexts. Every one is in NTT form over q_0..=q_ℓ and
//! carries its level ℓ, its exact scale and the fingerprint of its
//! parameters. Fields are `pub(crate)` so a wire format can be added inside
//! the crate; outside, only the accessors are visible.

use super::error::CkksError;
use super::params::Params;
use crate::math::poly::{Coeff, Ntt, RnsPoly};

/// An encoded (unencrypted) message m with m(ζ^(5^j)) ≈ scale · value_j.
#[derive(Clone, Debug, PartialEq)]
pub struct Plaintext {
    pub(crate) poly: RnsPoly<Ntt>,
    pub(crate) level: usize,
    pub(crate) scale: f64,
    pub(crate) fingerprint: u64,
}

/// A CKKS ciphertext (c0, c1) with c0 + c1·s ≈ m, or, straight out of a
/// tensor product and not yet relinearized, (c0, c1, c2) with
/// c0 + c1·s + c2·s² ≈ m. Degree 2 is worth keeping when the next consumer
/// is an addition or the secret-key holder: relinearization (a key switch)
/// is by far the most expensive operation, and decryption needs none.
#[derive(Clone, Debug, PartialEq)]
pub struct Ciphertext {
    /// c0, c1 (c2, c3): `MIN_PARTS..=MAX_PARTS` polynomials over q_0..q_ℓ.
    pub(crate) parts: Vec<RnsPoly<Ntt>>,
    pub(crate) level: usize,
    pub(crate) scale: f64,
    pub(crate) fingerprint: u64,
}

/// A relinearized ciphertext as its trimmed wire form arrives at the
/// secret-key holder: c0 still in coefficient form, as the wire carries
/// it, c1 in NTT form. Decryption adds c0 after the one inverse transform
/// of c1·s, so c0 is never transformed at all (two transforms per limb
/// fewer than reading it as a [`Ciphertext`]).
#[derive(Clone, Debug, PartialEq)]
pub struct TrimmedReply {
    pub(crate) c0: RnsPoly<Coeff>,
    pub(crate) c1: RnsPoly<Ntt>,
    pub(crate) level: usize,
    pub(crate) scale: f64,
    pub(crate) fingerprint: u64,
}

impl TrimmedReply {
    /// Its level ℓ.
    pub fn level(&self) -> usize {
        self.level
    }

    /// Its exact scale.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The same ciphertext in NTT form.
    pub fn into_ciphertext(self, params: &Params) -> Ciphertext {
        let c0 = self.c0.into_ntt(params.q_plans(self.level));
        Ciphertext {
            parts: vec![c0, self.c1],
            level: self.level,
            scale: self.scale,
            fingerprint: self.fingerprint,
        }
    }
}

/// Parts of a relinearized ciphertext.
pub const MIN_PARTS: usize = 2;
/// Most parts a ciphertext has: c0..c3. A tensor of two relinearized
/// ciphertexts has three; a tensor of such a product and a relinearized
/// ciphertext four — only ever decrypted (the decryptor evaluates any
/// degree in s), never relinearized.
pub const MAX_PARTS: usize = 4;

/// A symmetric ciphertext sent as (c0, seed): c1 is expanded from the
/// 32-byte seed, halving the size on the wire.
#[derive(Clone, Debug, PartialEq)]
pub struct SeededCiphertext {
    pub(crate) c0: RnsPoly<Ntt>,
    pub(crate) seed: [u8; 32],
    pub(crate) level: usize,
    pub(crate) scale: f64,
    pub(crate) fingerprint: u64,
}

macro_rules! meta {
    ($t:ty) => {
        impl $t {
            /// Level ℓ: the number of rescalings still possible.
            pub fn level(&self) -> usize {
                self.level
            }
            /// The exact scale (a real number, not necessarily a power of two).
            pub fn scale(&self) -> f64 {
                self.scale
            }
            /// Fingerprint of the parameters this belongs to.
            pub fn fingerprint(&self) -> u64 {
                self.fingerprint
            }
        }
    };
}
meta!(Plaintext);
meta!(Ciphertext);

impl Ciphertext {
    /// Degree in s: 1 once relinearized (or fresh), 2 after a tensor product.
    pub fn degree(&self) -> usize {
        self.parts.len() - 1
    }
}
meta!(SeededCiphertext);

impl SeededCiphertext {
    /// Expands the seed into the full ciphertext (c0, a(seed)), keeping c0's
    /// storage.
    pub fn expand(self, params: &Params) -> Result<Ciphertext, CkksError> {
        check_fingerprint(params, self.fingerprint)?;
        let c1 = crate::math::sampler::uniform_from_seed(
            &self.seed,
            params.q_moduli(self.level),
            params.n(),
        );
        Ok(Ciphertext {
            parts: vec![self.c0, c1],
            level: self.level,
            scale: self.scale,
            fingerprint: self.fingerprint,
        })
    }
}

/// `Err(ParamsMismatch)` unless `found` is the fingerprint of `params`.
pub(crate) fn check_fingerprint(params: &Params, found: u64) -> Result<(), CkksError> {
    let expected = params.fingerprint();
    if expected == found {
        Ok(())
    } else {
        Err(CkksError::ParamsMismatch { expected, found })
    }
}

/// `Err(ScaleOutOfRange)` unless 1 ≤ scale < Q_ℓ (a ciphertext whose scale
/// reaches the modulus can no longer be decrypted).
pub(crate) fn check_scale(
    params: &Params,
    op: &'static str,
    scale: f64,
    level: usize,
) -> Result<(), CkksError> {
    let max_log2 = params.log_q_at(level);
    let log2_scale = scale.log2();
    if scale.is_finite() && scale >= 1.0 && log2_scale < max_log2 {
        Ok(())
    } else {
        Err(CkksError::ScaleOutOfRange {
            op,
            log2_scale,
            max_log2,
        })
    }
}

/// `Err(NoSuchLevel)` above the top of the chain.
pub(crate) fn check_level(params: &Params, level: usize) -> Result<(), CkksError> {
    if level <= params.max_level() {
        Ok(())
    } else {
        Err(CkksError::NoSuchLevel {
            level,
            max: params.max_level(),
        })
    }
}
