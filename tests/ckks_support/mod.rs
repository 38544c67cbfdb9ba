//! Shared fixtures for the CKKS integration tests (INSECURE deterministic keys).
#![allow(dead_code)]

use flatcrypt::ckks::*;
use std::sync::Arc;

/// Everything a test needs, from fixed seeds (insecure by design).
pub struct Kit {
    pub params: Params,
    pub sk: Arc<SecretKey>,
    pub enc: Encoder,
    pub pke: Encryptor,
    pub ske: SymmetricEncryptor,
    pub dec: Decryptor,
    pub ev: Evaluator,
}

impl Kit {
    pub fn new(params: Params, steps: &[i64]) -> Kit {
        let mut kg = KeyGenerator::from_seed_insecure(&params, [9; 32]);
        let sk = Arc::new(kg.secret_key());
        let pk = kg.public_key(&sk).unwrap();
        let rlk = kg.relin_key(&sk).unwrap();
        let gk = kg.galois_keys(&sk, steps, true).unwrap();
        Kit {
            enc: Encoder::new(&params),
            pke: Encryptor::from_seed_insecure(&params, &pk, [1; 32]).unwrap(),
            ske: SymmetricEncryptor::from_seed_insecure(&params, sk.clone(), [2; 32]).unwrap(),
            dec: Decryptor::from_seed_insecure(&params, sk.clone(), [3; 32]).unwrap(),
            ev: Evaluator::new(&params, Some(rlk), gk).unwrap(),
            sk,
            params,
        }
    }

    /// Encrypts `v` (public key) at the top level and default scale.
    pub fn encrypt(&mut self, v: &[f64]) -> Ciphertext {
        let pt = self
            .enc
            .encode(v, self.params.max_level(), self.params.default_scale())
            .unwrap();
        self.pke.encrypt(&pt).unwrap()
    }

    pub fn decrypt(&self, ct: &Ciphertext) -> Vec<f64> {
        self.dec.decrypt_decode(ct).unwrap()
    }
}

/// −log2 of the largest absolute error over the first `want.len()` slots.
pub fn precision_bits(got: &[f64], want: &[f64]) -> f64 {
    let err = got
        .iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0f64, f64::max);
    -err.max(f64::MIN_POSITIVE).log2()
}

/// A deterministic vector of `n` values in [−1, 1].
pub fn values(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407)
        | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 52) as f64 * 2.0 - 1.0
        })
        .collect()
}
