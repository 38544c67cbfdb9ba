//! The decoder oracle shared by the cargo-fuzz target (fuzz/) and the
//! in-test fuzz run (tests/ckks_wire.rs): any bytes, decoded as every wire
//! type, must either be refused or re-encode to exactly themselves.

use super::error::ObjectKind;
use crate::ckks::{
    Ciphertext, EvaluationKeys, GaloisKeys, ModuliSpec, Params, ParamsLiteral, Plaintext,
    PublicKey, RelinKey, SecretDistribution, SecurityLevel, SeededCiphertext,
};

/// INSECURE tiny parameters (N = 16, q = 30, 20, 20 bits, P = 30 bits) so
/// that whole objects are a few hundred bytes and a fuzzer reaches their
/// payload. Never use for data.
pub fn tiny_insecure_params() -> Params {
    Params::new(ParamsLiteral {
        log_n: 4,
        moduli: ModuliSpec::Bits(vec![30, 20, 20]),
        special: ModuliSpec::Bits(vec![30]),
        log_scale: 20,
        secret: SecretDistribution::UniformTernary,
        security: SecurityLevel::Insecure,
        dnum: None,
    })
    .expect("the tiny fuzzing preset is consistent") // checked by tests/ckks_wire.rs
}

/// An accepted input whose re-encoding differs from it (a decoder bug).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind} decoded from {len} bytes but re-encodes differently")]
pub struct RoundTripMismatch {
    /// The type that accepted the bytes.
    pub kind: ObjectKind,
    /// Input length.
    pub len: usize,
}

/// Decodes `bytes` as every wire type; returns how many accepted them, or
/// the first type whose accepted object does not re-encode to `bytes`.
/// Accepted seeded ciphertexts (plain or trimmed) are also expanded and
/// accepted evaluation keys loaded into an evaluator, so those paths are
/// fuzzed too. The trimmed forms re-encode with the trim they carried.
pub fn check_all_decoders(params: &Params, bytes: &[u8]) -> Result<usize, RoundTripMismatch> {
    let mut accepted = 0;
    let mut check = |kind: ObjectKind, reencoded: Option<Vec<u8>>| match reencoded {
        None => Ok(()),
        Some(b) if b == bytes => {
            accepted += 1;
            Ok(())
        }
        Some(_) => Err(RoundTripMismatch {
            kind,
            len: bytes.len(),
        }),
    };
    macro_rules! try_type {
        ($t:ty, $extra:expr) => {
            check(
                <$t as super::object::WireObject>::KIND,
                <$t>::from_bytes(params, bytes).ok().map(|x| {
                    #[allow(clippy::redundant_closure_call)]
                    $extra(&x);
                    x.to_bytes(params)
                }),
            )?
        };
    }
    try_type!(Ciphertext, |_: &Ciphertext| ());
    try_type!(SeededCiphertext, |x: &SeededCiphertext| {
        let _ = x.clone().expand(params);
    });
    try_type!(Plaintext, |_: &Plaintext| ());
    try_type!(PublicKey, |_: &PublicKey| ());
    try_type!(RelinKey, |_: &RelinKey| ());
    try_type!(GaloisKeys, |_: &GaloisKeys| ());
    try_type!(EvaluationKeys, |x: &EvaluationKeys| {
        let _ = x.clone().into_evaluator(params);
    });
    check(
        ObjectKind::TrimmedCiphertext,
        Ciphertext::from_trimmed_bytes(params, bytes)
            .ok()
            .map(|(x, trim)| x.to_trimmed_bytes(params, trim).unwrap_or_default()),
    )?;
    check(
        ObjectKind::TrimmedSeededCiphertext,
        SeededCiphertext::from_trimmed_bytes(params, bytes)
            .ok()
            .map(|(x, c0_bits)| {
                let reencoded = x.to_trimmed_bytes(params, c0_bits).unwrap_or_default();
                let _ = x.expand(params);
                reencoded
            }),
    )?;
    Ok(accepted)
}
