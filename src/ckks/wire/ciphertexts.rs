//! Wire bodies of plaintexts and ciphertexts: level (u8), scale (f64 bits),
//! (for a ciphertext, its degree: u8, 1 or 2), then the packed polynomials
//! over q_0..q_ℓ (a seeded ciphertext sends c0 and the 32-byte seed of c1
//! instead of c1).

use super::codec::{Reader, Writer, poly_fits, poly_len};
use super::error::{ObjectKind, WireError};
use super::object::{WireObject, wire_methods};
use crate::ckks::ciphertext::{MAX_PARTS, MIN_PARTS};
use crate::ckks::{Ciphertext, Params, Plaintext, SeededCiphertext, Trim, TrimmedReply};

/// Whether `level` exists and each polynomial has its limbs q_0..q_ℓ.
fn fits_level(
    params: &Params,
    fingerprint: u64,
    level: usize,
    polys: &[&crate::math::poly::RnsPoly<crate::math::poly::Ntt>],
) -> bool {
    fingerprint == params.fingerprint()
        && level <= params.max_level()
        && polys
            .iter()
            .all(|p| poly_fits(p, params.q_moduli(level), params.n()))
}

/// level + scale.
const META_LEN: usize = 1 + 8;

impl WireObject for Ciphertext {
    const KIND: ObjectKind = ObjectKind::Ciphertext;
    fn fits(&self, params: &Params) -> bool {
        let parts: Vec<_> = self.parts.iter().collect();
        (MIN_PARTS..=MAX_PARTS).contains(&parts.len())
            && fits_level(params, self.fingerprint, self.level, &parts)
    }
    fn fingerprint_for(&self, _: &Params) -> u64 {
        self.fingerprint
    }
    fn body_len(&self, params: &Params) -> usize {
        META_LEN + 1 + self.parts.len() * poly_len(params.q_moduli(self.level), params.n())
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        let m = params.q_moduli(self.level);
        w.u8(self.level as u8); // level ≤ max_level < MAX_LIMBS = 64 (checked in fits)
        w.f64(self.scale);
        w.u8(self.degree() as u8); // 1 to 3 (checked in fits)
        for p in &self.parts {
            w.poly(p, m);
        }
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        let level = r.level(params)?;
        let scale = r.scale(params, level)?;
        let offset = r.pos();
        let degree = r.u8("degree")?;
        if !(MIN_PARTS..=MAX_PARTS).contains(&(degree as usize + 1)) {
            return Err(WireError::InvalidByte {
                offset,
                what: "degree",
                found: degree,
                allowed: "1 to 3",
            });
        }
        let (m, n) = (params.q_moduli(level), params.n());
        const NAMES: [&str; MAX_PARTS] = ["c0", "c1", "c2", "c3"];
        let parts = NAMES[..=degree as usize]
            .iter()
            .map(|name| r.poly(name, m, n))
            .collect::<Result<_, _>>()?;
        Ok(Ciphertext {
            parts,
            level,
            scale,
            fingerprint: params.fingerprint(),
        })
    }
}

impl WireObject for SeededCiphertext {
    const KIND: ObjectKind = ObjectKind::SeededCiphertext;
    fn fits(&self, params: &Params) -> bool {
        fits_level(params, self.fingerprint, self.level, &[&self.c0])
    }
    fn fingerprint_for(&self, _: &Params) -> u64 {
        self.fingerprint
    }
    fn body_len(&self, params: &Params) -> usize {
        META_LEN + 32 + poly_len(params.q_moduli(self.level), params.n())
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        w.u8(self.level as u8); // level ≤ max_level < 64 (checked in fits)
        w.f64(self.scale);
        w.bytes(&self.seed);
        w.poly(&self.c0, params.q_moduli(self.level));
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        let level = r.level(params)?;
        let scale = r.scale(params, level)?;
        let seed = r.array::<32>("seed")?;
        Ok(SeededCiphertext {
            c0: r.poly("c0", params.q_moduli(level), params.n())?,
            seed,
            level,
            scale,
            fingerprint: params.fingerprint(),
        })
    }
}

impl WireObject for Plaintext {
    const KIND: ObjectKind = ObjectKind::Plaintext;
    fn fits(&self, params: &Params) -> bool {
        fits_level(params, self.fingerprint, self.level, &[&self.poly])
    }
    fn fingerprint_for(&self, _: &Params) -> u64 {
        self.fingerprint
    }
    fn body_len(&self, params: &Params) -> usize {
        META_LEN + poly_len(params.q_moduli(self.level), params.n())
    }
    fn write_body(&self, params: &Params, w: &mut Writer) {
        w.u8(self.level as u8); // level ≤ max_level < 64 (checked in fits)
        w.f64(self.scale);
        w.poly(&self.poly, params.q_moduli(self.level));
    }
    fn read_body(params: &Params, r: &mut Reader<'_>) -> Result<Self, WireError> {
        let level = r.level(params)?;
        let scale = r.scale(params, level)?;
        Ok(Plaintext {
            poly: r.poly("m", params.q_moduli(level), params.n())?,
            level,
            scale,
            fingerprint: params.fingerprint(),
        })
    }
}

wire_methods!(Ciphertext, SeededCiphertext, Plaintext);

/// What a receiver expects of one message's header: the fields that change
/// what a ciphertext means. A reply rescaled (its scale field edited),
/// re-leveled or of another degree decrypts to another value — doubling the
/// scale field halves every command — and the header is not authenticated
/// by the ciphertext itself, so the receiver checks it against what its own
/// plan predicts instead of trusting the sender.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expect {
    /// The level the message arrives at.
    pub level: usize,
    /// Its scale (equal within the engine's `SCALE_TOLERANCE`).
    pub scale: f64,
    /// Its degree in s (1 to 3).
    pub degree: usize,
}

impl Expect {
    /// Whether `ct`'s header is this one.
    pub fn matches(&self, ct: &Ciphertext) -> bool {
        self.is(ct.level, ct.scale, ct.degree())
    }

    fn is(&self, level: usize, scale: f64, degree: usize) -> bool {
        level == self.level && degree == self.degree && crate::ckks::same_scale(scale, self.scale)
    }
}

impl Ciphertext {
    /// [`Ciphertext::from_bytes`], then refused unless its header is one of
    /// `expected`; returns the ciphertext and the index of the expectation
    /// it meets.
    pub fn from_bytes_expecting(
        params: &Params,
        bytes: &[u8],
        expected: &[Expect],
    ) -> Result<(Ciphertext, usize), WireError> {
        let ct = Ciphertext::from_bytes(params, bytes)?;
        let i = expected_index(ct.level, ct.scale, ct.degree(), expected)?;
        Ok((ct, i))
    }
}

impl TrimmedReply {
    /// [`TrimmedReply::from_trimmed_bytes`], then refused unless its header
    /// is one of `expected` and it trims no more than `max_trim` (a larger
    /// trim than the receiver planned for would add more error than its
    /// bound charges); returns the reply, its trim and the expectation's
    /// index.
    pub fn from_trimmed_bytes_expecting(
        params: &Params,
        bytes: &[u8],
        expected: &[Expect],
        max_trim: Trim,
    ) -> Result<(TrimmedReply, Trim, usize), WireError> {
        let (reply, trim) = TrimmedReply::from_trimmed_bytes(params, bytes)?;
        let i = expected_index(reply.level, reply.scale, 1, expected)?;
        if trim.c0_bits > max_trim.c0_bits || trim.c1_bits > max_trim.c1_bits {
            return Err(WireError::UnexpectedTrim {
                found: trim,
                max: max_trim,
            });
        }
        Ok((reply, trim, i))
    }
}

/// The index of the first expectation a header (level, scale, degree) meets.
fn expected_index(
    level: usize,
    scale: f64,
    degree: usize,
    expected: &[Expect],
) -> Result<usize, WireError> {
    expected
        .iter()
        .position(|e| e.is(level, scale, degree))
        .ok_or(WireError::UnexpectedHeader {
            level,
            log2_scale: scale.log2(),
            degree,
            expected: expected.len(),
        })
}
