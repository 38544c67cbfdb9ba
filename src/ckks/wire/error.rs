//! What a decoder found wrong, and where: every variant names the byte
//! offset (from the start of the buffer) of the field it rejects, so a peer
//! sending bad data can be diagnosed from the error alone.

use std::fmt;

/// The kind tag of a wire object (byte 6 of the header). Tags are fixed
/// forever: a new object type gets a new tag, never a reused one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum ObjectKind {
    /// A full ciphertext (c0, c1).
    Ciphertext = 1,
    /// A symmetric ciphertext (c0, seed of c1).
    SeededCiphertext = 2,
    /// An encoded plaintext.
    Plaintext = 3,
    /// The public encryption key.
    PublicKey = 4,
    /// The relinearization key.
    RelinKey = 5,
    /// A set of Galois (rotation / conjugation) keys.
    GaloisKeys = 6,
    /// The evaluation-key bundle (relinearization + Galois keys).
    EvaluationKeys = 7,
    /// A full ciphertext with the low bits of c0's and c1's coefficients
    /// rounded away (`Ciphertext::to_trimmed_bytes`).
    TrimmedCiphertext = 8,
    /// A seeded ciphertext with the low bits of c0's coefficients rounded
    /// away (`SeededCiphertext::to_trimmed_bytes`).
    TrimmedSeededCiphertext = 9,
}

impl ObjectKind {
    /// The kind with wire tag `tag`, if any.
    pub fn from_tag(tag: u8) -> Option<ObjectKind> {
        use ObjectKind::*;
        [
            Ciphertext,
            SeededCiphertext,
            Plaintext,
            PublicKey,
            RelinKey,
            GaloisKeys,
            EvaluationKeys,
            TrimmedCiphertext,
            TrimmedSeededCiphertext,
        ]
        .into_iter()
        .find(|k| *k as u8 == tag)
    }
}

impl fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// Why bytes were refused by a `from_bytes` decoder.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// The buffer ends inside a field.
    #[error("truncated at byte {offset}: {what} needs {needed} bytes, {available} left")]
    Truncated {
        /// Byte where the cut field starts.
        offset: usize,
        /// The field being read (e.g. "scale", "c0").
        what: &'static str,
        /// Bytes the field occupies.
        needed: usize,
        /// Bytes the buffer still holds from `offset` on.
        available: usize,
    },
    /// Bytes remain after a complete object.
    #[error("{extra} trailing bytes after the {kind} ending at byte {offset}")]
    TrailingBytes {
        /// First byte after the object, where the surplus starts.
        offset: usize,
        /// Bytes past the object's end.
        extra: usize,
        /// The object that decoded completely before them.
        kind: ObjectKind,
    },
    /// Not a flatcrypt CKKS object.
    #[error("bad magic {found:02x?} (expected \"FCKK\")")]
    BadMagic {
        /// The buffer's first four bytes.
        found: [u8; 4],
    },
    /// Written by a format version this build does not read.
    #[error("format version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version in the header (bytes 4–5, little-endian).
        found: u16,
        /// The only version this build decodes.
        supported: u16,
    },
    /// A different object type (or an unknown tag).
    #[error("kind tag {found} at byte 6 where a {expected} was expected")]
    WrongKind {
        /// The object the caller's decoder reads.
        expected: ObjectKind,
        /// Tag in the header; may match no [`ObjectKind`].
        found: u8,
    },
    /// A reserved or boolean byte with a value outside its domain.
    #[error("byte {offset} ({what}) is {found}, allowed: {allowed}")]
    InvalidByte {
        /// Position of the byte.
        offset: usize,
        /// The field it encodes (e.g. "reserved", "degree").
        what: &'static str,
        /// Its value.
        found: u8,
        /// The values the field accepts, in words (e.g. "0", "1 to 3").
        allowed: &'static str,
    },
    /// Written for other parameters.
    #[error("parameter mismatch: expected fingerprint {expected:016x}, found {found:016x}")]
    FingerprintMismatch {
        /// Fingerprint of the receiver's parameters (`Params::fingerprint`).
        expected: u64,
        /// Fingerprint of the parameters the sender wrote with.
        found: u64,
    },
    /// A level above the top of the chain.
    #[error("level {level} at byte {offset} exceeds the top level {max}")]
    LevelOutOfRange {
        /// Position of the level byte.
        offset: usize,
        /// The level it holds.
        level: usize,
        /// Highest level of the receiver's modulus chain.
        max: usize,
    },
    /// A scale that is not finite, below 1, or not below Q_ℓ.
    #[error("scale {scale:e} at byte {offset} is outside [1, 2^{max_log2:.2}) (level {level})")]
    ScaleOutOfRange {
        /// Position of the scale (an f64, little-endian).
        offset: usize,
        /// The scale it holds (may be NaN or infinite).
        scale: f64,
        /// Level of the object, which sets Q_ℓ.
        level: usize,
        /// log2(Q_ℓ) at that level: the scale must stay below 2^max_log2.
        max_log2: f64,
    },
    /// A residue that is not reduced modulo its limb's prime.
    #[error(
        "{poly}: limb {limb} coefficient {index} (byte {offset}) is {value}, not below its modulus {modulus}"
    )]
    CoefficientOutOfRange {
        /// Byte holding the coefficient's first bit.
        offset: usize,
        /// The polynomial being read (e.g. "c0", "key digit b").
        poly: &'static str,
        /// Index of the limb (RNS prime) in the polynomial's chain, from 0.
        limb: usize,
        /// Index of the coefficient within the limb, from 0.
        index: usize,
        /// The residue as decoded.
        value: u64,
        /// The limb's prime it must be below.
        modulus: u64,
    },
    /// Non-zero bits in the padding that ends a packed limb.
    #[error("{poly}: padding bits of limb {limb} at byte {offset} are not zero")]
    NonZeroPadding {
        /// The limb's last byte, which holds the padding.
        offset: usize,
        /// The polynomial being read (e.g. "c0", "key digit b").
        poly: &'static str,
        /// Index of the limb (RNS prime) in the polynomial's chain, from 0.
        limb: usize,
    },
    /// A key-switching key with another digit count than the parameters'.
    #[error(
        "key-switching key at byte {offset} has {found} digits, these parameters use {expected}"
    )]
    DigitCountMismatch {
        /// Position of the key's digit count.
        offset: usize,
        /// Digits the receiver's parameters decompose into.
        expected: usize,
        /// Digits the key declares.
        found: usize,
    },
    /// More Galois keys than distinct supported automorphisms.
    #[error("{count} Galois keys at byte {offset} exceed the {max} supported automorphisms")]
    TooManyGaloisKeys {
        /// Position of the key count.
        offset: usize,
        /// Keys the set declares.
        count: usize,
        /// Most a set can hold under the receiver's parameters (N/2).
        max: usize,
    },
    /// A Galois element that is even or not below 2N.
    #[error("Galois element {element} at byte {offset} is not odd and below 2N = {two_n}")]
    InvalidGaloisElement {
        /// Position of the element (a u32, little-endian).
        offset: usize,
        /// The element as decoded.
        element: u32,
        /// Twice the receiver's ring degree N: elements must be odd and below it.
        two_n: usize,
    },
    /// A valid Galois element that is neither a slot rotation nor conjugation.
    #[error(
        "Galois element {element} at byte {offset} is neither a rotation (5^k mod 2N) nor conjugation (2N-1)"
    )]
    UnsupportedGaloisElement {
        /// Position of the element (a u32, little-endian).
        offset: usize,
        /// The element as decoded.
        element: u32,
    },
    /// Galois keys repeated or not in canonical order.
    #[error(
        "Galois element {element} at byte {offset} is repeated or out of order (rotations by increasing step, then conjugation)"
    )]
    NonCanonicalGaloisOrder {
        /// Position of the offending element.
        offset: usize,
        /// The element that repeats or comes too late.
        element: u32,
    },
    /// A trim (low bits dropped per coefficient) above the level's limit:
    /// every coefficient keeps at least one bit, and the field is a byte.
    #[error("{poly}: trim of {bits} bits at byte {offset} exceeds the {max} allowed at this level")]
    TrimOutOfRange {
        /// Position of the trim byte.
        offset: usize,
        /// The polynomial it applies to ("c0" or "c1").
        poly: &'static str,
        /// Low bits per coefficient the sender says it dropped.
        bits: u32,
        /// Most bits that can be dropped at the object's level.
        max: u32,
    },
    /// A trimmed coefficient whose multiple of 2^trim is not below Q_ℓ.
    #[error(
        "{poly}: trimmed coefficient {index} (from byte {offset}) times 2^{trim} is not below Q of its level"
    )]
    TrimmedCoefficientOutOfRange {
        /// Byte holding the coefficient's first bit.
        offset: usize,
        /// The polynomial being read ("c0" or "c1").
        poly: &'static str,
        /// Index of the coefficient in the polynomial, from 0.
        index: usize,
        /// Low bits dropped per coefficient of this polynomial.
        trim: u32,
    },
    /// A well-formed trimmed ciphertext that drops more low bits than the
    /// receiver planned for (its error bound would not hold).
    #[error(
        "trim of {}/{} bits (c0/c1) exceeds the {}/{} the receiver expects",
        found.c0_bits, found.c1_bits, max.c0_bits, max.c1_bits
    )]
    UnexpectedTrim {
        /// Bits the ciphertext dropped from c0 and c1.
        found: crate::ckks::Trim,
        /// Most bits the receiver accepts for each (the decoder's `max_trim` argument).
        max: crate::ckks::Trim,
    },
    /// A well-formed ciphertext whose header (level, scale, degree) is none
    /// of those the receiver expects for the message: rescaled, re-leveled
    /// or of another degree, it would decrypt to another value.
    #[error(
        "header (level {level}, scale 2^{log2_scale:.4}, degree {degree}) matches none of the \
         {expected} the receiver expects for this message"
    )]
    UnexpectedHeader {
        /// Level the ciphertext declares.
        level: usize,
        /// log2 of the scale it declares.
        log2_scale: f64,
        /// Its degree in s (1 fresh or relinearized, 2 after a product).
        degree: usize,
        /// How many headers the receiver would accept (the `expected` list's length).
        expected: usize,
    },
}
