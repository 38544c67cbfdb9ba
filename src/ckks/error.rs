//! Errors of the CKKS layer: structured, so callers (and the `Scalar`
//! fault mechanism) can name what went wrong without parsing text.

/// A parameter set that [`super::Params::new`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// Ring degree outside what the security table or the code supports.
    #[error("log_n = {log_n} is out of range {min}..={max}")]
    LogNOutOfRange { log_n: u32, min: u32, max: u32 },
    /// No ciphertext moduli, or no special primes (hybrid key switching needs P).
    #[error("the {what} list is empty")]
    EmptyModuli { what: &'static str },
    /// A requested prime bit size cannot be served.
    #[error("modulus bit size {bits} is out of range {min}..={max} for N = {n}")]
    BitSizeOutOfRange {
        bits: u32,
        min: u32,
        max: u32,
        n: usize,
    },
    /// Not enough NTT-friendly primes near 2^bits.
    #[error("not enough NTT-friendly primes of {bits} bits for N = {n}")]
    NoPrimes { bits: u32, n: usize },
    /// An explicit prime that is not prime, not ≡ 1 mod 2N, or ≥ 2^62.
    #[error("{prime} is not an NTT-friendly prime below 2^62 for N = {n} (needs p prime, p ≡ 1 mod {two_n})", two_n = 2 * n)]
    NotNttFriendly { prime: u64, n: usize },
    /// The same prime appears twice in Q ∪ P.
    #[error("prime {prime} appears twice in the modulus chain")]
    DuplicatePrime { prime: u64 },
    /// P too small for the largest key-switching digit (noise would explode).
    #[error(
        "special modulus P ({p_bits:.1} bits) is smaller than the largest key-switching digit ({digit_bits:.1} bits): add special primes or raise dnum"
    )]
    SpecialTooSmall { p_bits: f64, digit_bits: f64 },
    /// Scale out of range: zero, larger than the top prime the first
    /// rescale divides by, or not below the whole modulus.
    #[error(
        "log_scale = {log_scale} must be in 1..={max} (at most the size of the top prime q_L, \
         which the first rescale divides by, and below log2 Q)"
    )]
    ScaleTooLarge { log_scale: u32, max: u32 },
    /// Digit count outside 1..=number of ciphertext moduli.
    #[error("dnum = {dnum} must be in 1..={limbs}")]
    InvalidDnum { dnum: usize, limbs: usize },
    /// Too many limbs for the fixed-size RNS buffers.
    #[error("{limbs} limbs exceed the maximum of {max}")]
    TooManyLimbs { limbs: usize, max: usize },
    /// The modulus is too large for the requested security level.
    #[error(
        "log2(QP) = {log_qp:.1} bits exceeds the {limit}-bit limit for N = {n} at {level}-bit security"
    )]
    Insecure {
        log_qp: f64,
        limit: u32,
        n: usize,
        level: u32,
    },
}

/// A CKKS operation that could not be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CkksError {
    /// The operation needs a level the operand no longer has.
    #[error("{op}: no level left (operand at level {level})")]
    LevelExhausted { op: &'static str, level: usize },
    /// A scale that is non-positive, not finite, or too large for the modulus.
    #[error("{op}: scale 2^{log2_scale:.2} is outside the allowed range (2^0, 2^{max_log2:.2})")]
    ScaleOutOfRange {
        op: &'static str,
        log2_scale: f64,
        max_log2: f64,
    },
    /// Operand scales differ and cannot be aligned (plaintexts, or level 0).
    #[error("{op}: scales 2^{a_log2:.4} and 2^{b_log2:.4} differ and cannot be aligned")]
    ScaleMismatch {
        op: &'static str,
        a_log2: f64,
        b_log2: f64,
    },
    /// An operand belongs to other parameters.
    #[error("parameter mismatch: expected fingerprint {expected:016x}, found {found:016x}")]
    ParamsMismatch { expected: u64, found: u64 },
    /// A value too large to encode at this level and scale.
    #[error(
        "value {max_abs:e} too large: |value| must stay below {limit:e} at level {level} and scale 2^{log2_scale:.1}"
    )]
    ValueTooLarge {
        max_abs: f64,
        limit: f64,
        level: usize,
        log2_scale: f64,
    },
    /// NaN or ±∞ among the values.
    #[error("value at index {index} is not finite")]
    NonFinite { index: usize },
    /// More values than slots.
    #[error("{given} values do not fit in {slots} slots")]
    TooManyValues { given: usize, slots: usize },
    /// A ciphertext degree the operation does not take (key switching needs
    /// degree 1, relinearization at most 2, a product's degree is at most 3),
    /// or a ciphertext with no parts.
    #[error(
        "{op}: unsupported ciphertext degree {degree} (rotations need 1, relinearization at \
         most 2, a product at most 3)"
    )]
    Degree { op: &'static str, degree: usize },
    /// A level above the top of the chain.
    #[error("level {level} does not exist (top level is {max})")]
    NoSuchLevel { level: usize, max: usize },
    /// Rotation without the matching Galois key.
    #[error("no Galois key for rotation by {step} slots")]
    MissingGaloisKey { step: i64 },
    /// Conjugation without the conjugation key.
    #[error("no Galois key for conjugation")]
    MissingConjugationKey,
    /// Multiplication without a relinearization key.
    #[error("no relinearization key")]
    MissingRelinKey,
    /// A tensor rescaled before its relinearization: the relinearization
    /// key's digits (above P) are sized for a product's scale, where their
    /// key-switch error is negligible; at this scale it would not be.
    #[error(
        "relinearize: the tensor is at scale 2^{log2_scale:.1}, below a product's scale \
         2^{min_log2:.1}: relinearize (or settle) before rescaling"
    )]
    RelinearizeAfterRescale { log2_scale: f64, min_log2: f64 },
    /// `dot` on empty or mismatched slices.
    #[error("dot: needs two non-empty slices of equal length, got {a} and {b}")]
    DotLengths { a: usize, b: usize },
    /// Secret key bytes of the wrong length or content.
    #[error("malformed secret key bytes: {reason}")]
    MalformedKey { reason: &'static str },
    /// The OS random source failed.
    #[error("{0}")]
    Entropy(String),
    /// A flooded decryption refused: its noise would be non-finite or
    /// larger than the caller accepts (see `Flooding`).
    #[error(
        "flooded decryption refused: {reason} (noise estimate {noise_std:e}, {stat_bits} \
         statistical bits, budget {budget}: {slot_std:e} per slot, at most {max_slot_std:e} accepted)"
    )]
    Flooding {
        reason: &'static str,
        noise_std: f64,
        stat_bits: u32,
        budget: u64,
        slot_std: f64,
        max_slot_std: f64,
    },
    /// A wire trim above what the level allows (see `Trim::max_bits`).
    #[error("{poly}: a trim of {bits} bits exceeds the {max} allowed at this level")]
    TrimOutOfRange {
        poly: &'static str,
        bits: u32,
        max: u32,
    },
    /// Bytes from a peer that the wire decoder refused.
    #[error("wire format: {0}")]
    Wire(#[from] super::wire::WireError),
}

/// The evaluator's error type (the same enum; the alias reads better at call sites).
pub type EvalError = CkksError;
