//! The wire format: a compact, versioned, validated binary form of
//! ciphertexts and public keys, for the plant ↔ cloud link.
//!
//! Every object is a 16-byte header (magic `FCKK`, format version, kind tag,
//! reserved byte, parameter fingerprint) followed by a body whose layout is
//! fixed by the parameters; polynomials are bit-packed, each residue of
//! limb i in ⌈log2 q_i⌉ bits (a 40-bit limb takes 5 bytes per coefficient
//! instead of 8). Decoding checks everything and never panics: see
//! docs/wire-format.md for the byte layout and the list of checks.
//!
//! The secret key is not part of this format (see
//! [`crate::ckks::SecretKey::export_insecure_bytes`]).

mod ciphertexts;
mod codec;
mod error;
pub mod fuzzing;
mod keys;
pub(crate) mod object;
pub(crate) mod trimmed;

pub use ciphertexts::Expect;
pub use codec::{HEADER_LEN, MAGIC, VERSION};
pub use error::{ObjectKind, WireError};
pub use keys::EvaluationKeys;
