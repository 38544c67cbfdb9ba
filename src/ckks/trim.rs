//! How many low bits of a ciphertext's coefficients the trimmed wire form
//! drops, and the error that adds to a decryption (docs/wire-format.md,
//! "Trimmed ciphertexts"; docs/noise.md for the constants' conventions).
//!
//! Rounding every coefficient of c0 to a multiple of 2^k0 adds a
//! polynomial δ0 and rounding c1 adds δ1·s to c0 + c1·s, with δ0, δ1 of
//! independent coefficients uniform on 2^k values (variance
//! v(k) = (4^k − 1)/12: a ciphertext's coefficients are uniform modulo
//! Q_ℓ). In a slot, δ0(ζ) has variance N·v(k0) (the canonical embedding
//! sums N coefficients), its real part half; δ1(ζ)·s(ζ) has variance
//! N·v(k1)·‖s‖², ‖s‖² averaging 2N/3 over the slots (Parseval) and over
//! uniform ternary keys, at most N.

use super::params::{Params, SecretDistribution};
use super::wire::trimmed::max_trim;

/// Low bits dropped from every coefficient of c0 and c1 by the trimmed wire
/// form (`Ciphertext::to_trimmed_bytes`; a seeded ciphertext trims c0
/// only). Chosen below the noise, they cost nothing in precision and save
/// up to half the downlink.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct Trim {
    /// Bits dropped from each coefficient of c0 (error δ0, |δ0| ≤ 2^(k0−1)).
    pub c0_bits: u32,
    /// Bits dropped from each coefficient of c1 (error δ1·s).
    pub c1_bits: u32,
}

/// The error trimming adds to each decrypted slot, in decoded units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrimNoise {
    /// Standard deviation of the real part of a slot, averaged over the
    /// slots (mean secret weight 2N/3): √(N/2·(v(k0) + (2N/3)·v(k1)))/scale.
    pub std: f64,
    /// High-probability bound on |error| of any slot, with docs/noise.md's
    /// constants (6 standard deviations for one random factor, 16 for a
    /// product of two, worst-case weight h = N):
    /// (6·√(N·v(k0)) + 16·√(N·N·v(k1)))/scale.
    pub bound: f64,
}

/// Variance of the rounding error of a uniform residue to a multiple of
/// 2^k: uniform on 2^k consecutive integers.
fn rounding_variance(k: u32) -> f64 {
    ((4f64).powi(k as i32) - 1.0) / 12.0
}

/// Mean and worst-case squared norm ‖s‖² of the secret (its Hamming
/// weight for a ternary secret).
fn secret_weight(params: &Params) -> (f64, f64) {
    let n = params.n() as f64;
    match params.literal().secret {
        SecretDistribution::UniformTernary => (2.0 * n / 3.0, n),
    }
}

impl Trim {
    /// No trimming: the decoded ciphertext is the sent one.
    pub const NONE: Trim = Trim {
        c0_bits: 0,
        c1_bits: 0,
    };

    /// The largest trim (per polynomial) the format accepts at `level`:
    /// ⌈log2 Q_ℓ⌉ − 1 (each coefficient keeps a bit), at most 255; 0 at a
    /// level that does not exist.
    pub fn max_bits(params: &Params, level: usize) -> u32 {
        max_trim(params, level)
    }

    /// The error this trim adds to each decrypted slot of a ciphertext at
    /// `scale` (it does not depend on the level).
    pub fn added_error(&self, params: &Params, scale: f64) -> TrimNoise {
        let n = params.n() as f64;
        let (h_mean, h_max) = secret_weight(params);
        let (v0, v1) = (
            rounding_variance(self.c0_bits),
            rounding_variance(self.c1_bits),
        );
        TrimNoise {
            std: (n / 2.0 * (v0 + h_mean * v1)).sqrt() / scale,
            bound: (6.0 * (n * v0).sqrt() + 16.0 * (n * h_max * v1).sqrt()) / scale,
        }
    }

    /// The trim dropping the most bits (k0 + k1, then the smaller error)
    /// whose [`TrimNoise::bound`] stays within `max_error` for a ciphertext
    /// at `level` and `scale`; [`Trim::NONE`] when nothing fits (or
    /// `max_error` is not a positive number, or the level does not exist).
    pub fn for_budget(params: &Params, level: usize, scale: f64, max_error: f64) -> Trim {
        Self::best(
            params,
            level,
            scale,
            max_error,
            Self::max_bits(params, level),
        )
    }

    /// [`Trim::for_budget`] for a seeded ciphertext: c0 only (c1 is a seed).
    pub fn for_budget_seeded(params: &Params, level: usize, scale: f64, max_error: f64) -> Trim {
        Self::best(params, level, scale, max_error, 0)
    }

    fn best(params: &Params, level: usize, scale: f64, max_error: f64, c1_max: u32) -> Trim {
        let max = Self::max_bits(params, level);
        let fits = |t: &Trim| t.added_error(params, scale).bound <= max_error;
        let mut best = Trim::NONE;
        for c1_bits in 0..=c1_max.min(max) {
            // The bound grows with c0_bits: the largest that fits, if any.
            let Some(c0_bits) = (0..=max)
                .rev()
                .find(|&c0_bits| fits(&Trim { c0_bits, c1_bits }))
            else {
                break; // c1_bits alone already exceeds the budget
            };
            let t = Trim { c0_bits, c1_bits };
            let (got, have) = (t.c0_bits + t.c1_bits, best.c0_bits + best.c1_bits);
            let smaller =
                || t.added_error(params, scale).bound < best.added_error(params, scale).bound;
            if got > have || (got == have && smaller()) {
                best = t;
            }
        }
        best
    }
}
