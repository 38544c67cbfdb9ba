//! Errors of the CKKS layer: structured, so callers (and the `Scalar`
//! fault mechanism) can name what went wrong without parsing text.

/// A parameter set that [`super::Params::new`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// Ring degree outside what the security table or the code supports.
    #[error("log_n = {log_n} is out of range {min}..={max}")]
    LogNOutOfRange {
        /// The requested log₂ N.
        log_n: u32,
        /// Smallest log₂ N supported.
        min: u32,
        /// Largest log₂ N supported.
        max: u32,
    },
    /// No ciphertext moduli, or no special primes (hybrid key switching needs P).
    #[error("the {what} list is empty")]
    EmptyModuli {
        /// Which list (ciphertext or special moduli).
        what: &'static str,
    },
    /// A requested prime bit size cannot be served.
    #[error("modulus bit size {bits} is out of range {min}..={max} for N = {n}")]
    BitSizeOutOfRange {
        /// The requested size.
        bits: u32,
        /// Smallest size served.
        min: u32,
        /// Largest size served (a 62-bit word minus headroom).
        max: u32,
        /// Ring degree N (primes must be ≡ 1 mod 2N).
        n: usize,
    },
    /// Not enough NTT-friendly primes near 2^bits.
    #[error("not enough NTT-friendly primes of {bits} bits for N = {n}")]
    NoPrimes {
        /// The requested size.
        bits: u32,
        /// Ring degree N.
        n: usize,
    },
    /// An explicit prime that is not prime, not ≡ 1 mod 2N, or ≥ 2^62.
    #[error("{prime} is not an NTT-friendly prime below 2^62 for N = {n} (needs p prime, p ≡ 1 mod {two_n})", two_n = 2 * n)]
    NotNttFriendly {
        /// The refused value.
        prime: u64,
        /// Ring degree N.
        n: usize,
    },
    /// The same prime appears twice in Q ∪ P.
    #[error("prime {prime} appears twice in the modulus chain")]
    DuplicatePrime {
        /// The repeated prime (CRT needs distinct moduli).
        prime: u64,
    },
    /// P too small for the largest key-switching digit (noise would explode).
    #[error(
        "special modulus P ({p_bits:.1} bits) is smaller than the largest key-switching digit ({digit_bits:.1} bits): add special primes or raise dnum"
    )]
    SpecialTooSmall {
        /// log₂ P.
        p_bits: f64,
        /// log₂ of the largest digit's modulus.
        digit_bits: f64,
    },
    /// Scale out of range: zero, larger than the top prime the first
    /// rescale divides by, or not below the whole modulus.
    #[error(
        "log_scale = {log_scale} must be in 1..={max} (at most the size of the top prime q_L, \
         which the first rescale divides by, and below log2 Q)"
    )]
    ScaleTooLarge {
        /// The requested log₂ Δ.
        log_scale: u32,
        /// The largest log₂ Δ these moduli allow.
        max: u32,
    },
    /// Digit count outside 1..=number of ciphertext moduli.
    #[error("dnum = {dnum} must be in 1..={limbs}")]
    InvalidDnum {
        /// The requested digit count.
        dnum: usize,
        /// Number of ciphertext moduli, the largest digit count.
        limbs: usize,
    },
    /// Too many limbs for the fixed-size RNS buffers.
    #[error("{limbs} limbs exceed the maximum of {max}")]
    TooManyLimbs {
        /// Limbs requested.
        limbs: usize,
        /// Capacity of the buffers.
        max: usize,
    },
    /// The modulus is too large for the requested security level.
    #[error(
        "log2(QP) = {log_qp:.1} bits exceeds the {limit}-bit limit for N = {n} at {level}-bit security"
    )]
    Insecure {
        /// log₂ QP of the requested moduli.
        log_qp: f64,
        /// The security table's bound on log₂ QP.
        limit: u32,
        /// Ring degree N.
        n: usize,
        /// Security level required, bits.
        level: u32,
    },
}

/// A CKKS operation that could not be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CkksError {
    /// The operation needs a level the operand no longer has.
    #[error("{op}: no level left (operand at level {level})")]
    LevelExhausted {
        /// The operation that needed a level.
        op: &'static str,
        /// The operand's level.
        level: usize,
    },
    /// A scale that is non-positive, not finite, or too large for the modulus.
    #[error("{op}: scale 2^{log2_scale:.2} is outside the allowed range (2^0, 2^{max_log2:.2})")]
    ScaleOutOfRange {
        /// The operation that met the scale.
        op: &'static str,
        /// log₂ of the offending scale.
        log2_scale: f64,
        /// log₂ of the largest scale the modulus allows.
        max_log2: f64,
    },
    /// Operand scales differ and cannot be aligned (plaintexts, or level 0).
    #[error("{op}: scales 2^{a_log2:.4} and 2^{b_log2:.4} differ and cannot be aligned")]
    ScaleMismatch {
        /// The operation that needed equal scales.
        op: &'static str,
        /// log₂ of the first operand's scale.
        a_log2: f64,
        /// log₂ of the second operand's scale.
        b_log2: f64,
    },
    /// An operand belongs to other parameters.
    #[error("parameter mismatch: expected fingerprint {expected:016x}, found {found:016x}")]
    ParamsMismatch {
        /// Fingerprint of the evaluator's parameters.
        expected: u64,
        /// Fingerprint the operand carries.
        found: u64,
    },
    /// A value too large to encode at this level and scale.
    #[error(
        "value {max_abs:e} too large: |value| must stay below {limit:e} at level {level} and scale 2^{log2_scale:.1}"
    )]
    ValueTooLarge {
        /// Largest |value| given.
        max_abs: f64,
        /// Largest |value| that decodes correctly here.
        limit: f64,
        /// Level encoded at.
        level: usize,
        /// log₂ of the scale encoded at.
        log2_scale: f64,
    },
    /// NaN or ±∞ among the values.
    #[error("value at index {index} is not finite")]
    NonFinite {
        /// First offending position.
        index: usize,
    },
    /// More values than slots.
    #[error("{given} values do not fit in {slots} slots")]
    TooManyValues {
        /// Values given.
        given: usize,
        /// Slots available (N/2).
        slots: usize,
    },
    /// A ciphertext degree the operation does not take (key switching needs
    /// degree 1, relinearization at most 2, a product's degree is at most 3),
    /// or a ciphertext with no parts.
    #[error(
        "{op}: unsupported ciphertext degree {degree} (rotations need 1, relinearization at \
         most 2, a product at most 3)"
    )]
    Degree {
        /// The operation refused.
        op: &'static str,
        /// The operand's degree (parts − 1).
        degree: usize,
    },
    /// A level above the top of the chain.
    #[error("level {level} does not exist (top level is {max})")]
    NoSuchLevel {
        /// The requested level.
        level: usize,
        /// The top level of the chain.
        max: usize,
    },
    /// Rotation without the matching Galois key.
    #[error("no Galois key for rotation by {step} slots")]
    MissingGaloisKey {
        /// The rotation asked for, slots.
        step: i64,
    },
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
    RelinearizeAfterRescale {
        /// log₂ of the tensor's scale.
        log2_scale: f64,
        /// log₂ of the smallest product scale the key is sized for.
        min_log2: f64,
    },
    /// `dot` on empty or mismatched slices.
    #[error("dot: needs two non-empty slices of equal length, got {a} and {b}")]
    DotLengths {
        /// Length of the first slice.
        a: usize,
        /// Length of the second slice.
        b: usize,
    },
    /// Secret key bytes of the wrong length or content.
    #[error("malformed secret key bytes: {reason}")]
    MalformedKey {
        /// What was wrong with the bytes.
        reason: &'static str,
    },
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
        /// Why it was refused.
        reason: &'static str,
        /// Estimated standard deviation of the ciphertext's own noise.
        noise_std: f64,
        /// Statistical security bits the flooding targets.
        stat_bits: u32,
        /// Decryptions per key the flooding is sized for.
        budget: u64,
        /// Standard deviation the flooding would add per slot.
        slot_std: f64,
        /// Largest per-slot standard deviation the caller accepts.
        max_slot_std: f64,
    },
    /// A wire trim above what the level allows (see `Trim::max_bits`).
    #[error("{poly}: a trim of {bits} bits exceeds the {max} allowed at this level")]
    TrimOutOfRange {
        /// Which polynomial (c0, c1) would be trimmed.
        poly: &'static str,
        /// The trim asked for.
        bits: u32,
        /// The most the level allows.
        max: u32,
    },
    /// Bytes from a peer that the wire decoder refused.
    #[error("wire format: {0}")]
    Wire(#[from] super::wire::WireError),
}

/// The evaluator's error type (the same enum; the alias reads better at call sites).
pub type EvalError = CkksError;
