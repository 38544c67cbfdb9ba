//! RNS-CKKS: parameters, encoder, keys, encryption, evaluation.
//!
//! # Levels and scales
//!
//! Every ciphertext is in NTT form over q_0..q_ℓ and carries its level ℓ
//! and its **exact scale** s (an f64, not necessarily a power of two):
//! decrypting gives a message m with m(ζ^(5^j)) ≈ s·value_j.
//!
//! | operation | level | scale |
//! |---|---|---|
//! | `add`, `sub` (ct, ct) | min of the two (after alignment) | the target's (see below) |
//! | `add_plain`, `add_const`, `neg` | unchanged | unchanged |
//! | `mul_const(c)`, c integer, \|c\| ≤ 2^20 | unchanged | unchanged |
//! | `mul_const(c)`, other c | −1 | s²/q_ℓ (c encoded as round(c·s), then rescale) |
//! | `mul_plain` | unchanged | s·s_pt |
//! | `mul` (tensor + relinearize) | min | s₁·s₂ |
//! | `rescale` | −1 | s/q_ℓ |
//! | `mul_relin_rescale`, `dot` | min − 1 | s₁·s₂/q_ℓ |
//! | `rotate`, `conjugate` | unchanged | unchanged |
//! | `drop_level` | chosen | unchanged |
//!
//! **Alignment on add.** Operands at the same level whose scales agree to a
//! relative 2^-32 are added directly. Otherwise the operand at the higher
//! level (or `a`, at equal levels) is dropped to one level above the target,
//! multiplied by the exact integer K = round(s_target·q/s_self) and rescaled
//! by q; its recorded scale s_self·K/q is exact (up to f64 rounding), and it
//! differs from s_target by a relative |s_self·K/q − s_target|/s_target ≤
//! s_self/(2·q·s_target) ≈ 1/(2K) ≈ 2^-(log2 q + 1). The sum is read at
//! s_target, so the converted operand's value carries at most that relative
//! error. Nothing overwrites a scale to hide a mismatch.
//!
//! # Noise constants (uniform ternary secret, σ = 3.2; N the ring degree)
//!
//! Per-slot standard deviations of the error, in **coefficient units**
//! (divide by the scale for decoded units); worst cases are about 6× larger
//! (maximum over N/2 slots of a near-Gaussian):
//! - encoding rounding: √(N/24);
//! - fresh public-key encryption (encrypt at Q·P, divide by P): √(N/2)·√((1 + 2N/3)/12) ≈ N/6;
//! - fresh symmetric encryption: σ·√(N/2);
//! - rescale rounding (added after dividing by q_ℓ): ≈ N/6;
//! - key switching (relinearize, rotate): √(N/2)·√(dnum·N·σ²·(Q_j/P)²/12 + (1 + 2N/3)/12),
//!   with Q_j the largest digit product — ≈ 1.1·N when Q_j ≈ P, dnum = 3;
//!   in `mul_relin_rescale` it is then divided by q_ℓ;
//! - trimmed wire forms (k0, k1 low bits dropped from c0, c1; [`Trim`]):
//!   √(N/2·(v(k0) + (2N/3)·v(k1))), v(k) = (4^k − 1)/12;
//! - constants in `mul_const`: |c − round(c·s)/s| ≤ 1/(2·s) per unit of |x|;
//!   in `add_const`: ≤ 1/(2·scale) absolute.
//!
//! At N = 2^14, Δ = 2^40: fresh pk ≈ 2^-28.6, symmetric ≈ 2^-31.8,
//! rescale ≈ 2^-28.6, rotation ≈ 2^-25.8 (decoded units, standard deviation).

#![warn(missing_docs)]

mod align;
pub mod bench;
mod ciphertext;
mod decryptor;
mod encoder;
mod encryptor;
mod error;
mod evaluator;
mod fft;
mod keys;
mod keyswitch;
mod levels;
mod params;
mod presets;
mod products;
pub mod public;
mod rotation;
mod security;
mod trim;
pub mod wire;

pub use ciphertext::{Ciphertext, Plaintext, SeededCiphertext, TrimmedReply};
pub use decryptor::{
    DEFAULT_DECRYPTION_BUDGET, DEFAULT_MAX_FLOODING_STD, DEFAULT_STAT_BITS, Decryptor, Flooding,
    Received,
};
pub use encoder::{Encoder, HEADROOM_BITS};
pub use encryptor::{Encryptor, SymmetricEncryptor};
pub use error::{CkksError, EvalError, ParamsError};
pub use evaluator::{
    EXACT_INTEGER_LIMIT, Evaluator, SCALE_TOLERANCE, is_exact_integer, same_scale,
};
pub use keys::{GaloisKey, GaloisKeys, KeyGenerator, KeySwitchKey, PublicKey, RelinKey, SecretKey};
pub use params::{ModuliSpec, Params, ParamsLiteral, SecretDistribution};
pub use presets::{BASE_MAGNITUDE_BITS, DEFAULT_LOG_SCALE, SECURE_LOG_N};
pub use public::{CloudHeld, cloud_held};
pub use security::{SecurityLevel, max_log_qp};
pub use trim::{Trim, TrimNoise};
pub use wire::{EvaluationKeys, WireError};
