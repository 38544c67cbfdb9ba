//! flatcrypt: encrypted observer-based control of differentially flat systems.
//!
//! A flat system is mapped to chains of integrators (its Brunovsky form); on
//! those chains the observer and the feedback are polynomial circuits, which
//! CKKS evaluates on ciphertexts. The circuit is written once against
//! [`scalar::Scalar`] and run with `f64` (clear), [`scalar::Fixed`]
//! (quantized), [`scalar::Cipher`] (CKKS) or [`scalar::Bound`] (noise and
//! depth prediction).
//!
//! Layers, each depending only on those listed before it:
//! [`math`] → [`ckks`] → [`scalar`] → [`control`] → [`flat`] → [`closed_loop`].

// Lets `flat_system!` name `::flatcrypt` from inside this crate too.
extern crate self as flatcrypt;

/// Builds a flat system from a compact description (see `docs/flat-systems.md`).
pub use flatcrypt_macros::flat_system;

pub mod ckks;
#[cfg(feature = "cli")]
pub mod cli;
pub mod closed_loop;
pub mod control;
pub mod flat;
pub mod math;
pub mod scalar;
