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

pub mod ckks;
pub mod cli;
pub mod closed_loop;
pub mod control;
pub mod flat;
pub mod math;
pub mod scalar;
