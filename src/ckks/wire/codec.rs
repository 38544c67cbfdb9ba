//! The byte-level machinery shared by every wire object: the 16-byte
//! header, little-endian scalars, and RNS polynomials bit-packed limb by
//! limb (each residue of limb i in ⌈log2 q_i⌉ bits, LSB first).

use super::error::{ObjectKind, WireError};
use crate::ckks::Params;
use crate::math::modular::Modulus;
use crate::math::poly::{Ntt, RnsPoly};

/// The four bytes that open every object.
pub const MAGIC: [u8; 4] = *b"FCKK";
/// The only format version this build writes and reads.
pub const VERSION: u16 = 2;
/// Magic (4) + version (2) + kind (1) + reserved (1) + fingerprint (8).
pub const HEADER_LEN: usize = 16;

/// Bits per residue of a limb: ⌈log2 q⌉ (q is an odd prime, never a power of two).
fn limb_bits(m: &Modulus) -> u32 {
    m.bits()
}

/// Bytes of one packed limb of degree `n`.
fn limb_len(m: &Modulus, n: usize) -> usize {
    (n * limb_bits(m) as usize).div_ceil(8)
}

/// Bytes of a packed polynomial over `moduli`.
pub(crate) fn poly_len(moduli: &[Modulus], n: usize) -> usize {
    moduli.iter().map(|m| limb_len(m, n)).sum()
}

/// Whether `poly` has degree `n` and exactly one limb per modulus, so that
/// encoding it against `moduli` is meaningful.
pub(crate) fn poly_fits(poly: &RnsPoly<Ntt>, moduli: &[Modulus], n: usize) -> bool {
    poly.n == n && poly.data.len() == n * moduli.len()
}

/// Appends fields to a buffer that starts with a header.
pub(crate) struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// A buffer holding the header; `capacity` is the full object length.
    pub fn new(kind: ObjectKind, fingerprint: u64, capacity: usize) -> Writer {
        let mut buf = Vec::with_capacity(capacity);
        buf.extend_from_slice(&MAGIC);
        buf.extend_from_slice(&VERSION.to_le_bytes());
        buf.push(kind as u8);
        buf.push(0);
        buf.extend_from_slice(&fingerprint.to_le_bytes());
        Writer { buf }
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn u16(&mut self, v: u16) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_bits().to_le_bytes());
    }

    pub fn bytes(&mut self, v: &[u8]) {
        self.buf.extend_from_slice(v);
    }

    /// Packs limb i of `poly` in ⌈log2 q_i⌉ bits per residue (callers check
    /// [`poly_fits`] first; residues are masked, so a bad one cannot spill).
    pub fn poly(&mut self, poly: &RnsPoly<Ntt>, moduli: &[Modulus]) {
        for (limb, m) in poly.data.chunks_exact(poly.n.max(1)).zip(moduli) {
            let bits = limb_bits(m);
            let mask = (1u128 << bits) - 1;
            let start = self.buf.len();
            self.buf.resize(start + limb_len(m, limb.len()), 0);
            let out = &mut self.buf[start..];
            // Whole 64-bit words while they last, then the tail bytes.
            let (mut acc, mut have, mut pos) = (0u128, 0u32, 0usize);
            for &v in limb {
                acc |= (v as u128 & mask) << have;
                have += bits;
                if have >= 64 {
                    out[pos..pos + 8].copy_from_slice(&(acc as u64).to_le_bytes());
                    pos += 8;
                    acc >>= 64;
                    have -= 64;
                }
            }
            for b in &mut out[pos..] {
                *b = acc as u8;
                acc >>= 8;
            }
        }
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads fields in order, tracking the offset for error messages.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    kind: ObjectKind,
}

impl<'a> Reader<'a> {
    /// Checks the header (magic, version, kind, reserved byte, fingerprint)
    /// and positions the reader at the body.
    pub fn open(params: &Params, bytes: &'a [u8], kind: ObjectKind) -> Result<Self, WireError> {
        let mut r = Reader {
            bytes,
            pos: 0,
            kind,
        };
        let magic = r.array::<4>("magic")?;
        if magic != MAGIC {
            return Err(WireError::BadMagic { found: magic });
        }
        let version = r.u16("version")?;
        if version != VERSION {
            return Err(WireError::UnsupportedVersion {
                found: version,
                supported: VERSION,
            });
        }
        let tag = r.u8("kind")?;
        if tag != kind as u8 {
            return Err(WireError::WrongKind {
                expected: kind,
                found: tag,
            });
        }
        r.flag("reserved", 0, "0")?;
        let found = u64::from_le_bytes(r.array::<8>("fingerprint")?);
        let expected = params.fingerprint();
        if found != expected {
            return Err(WireError::FingerprintMismatch { expected, found });
        }
        Ok(r)
    }

    /// Offset of the next unread byte.
    pub fn pos(&self) -> usize {
        self.pos
    }

    pub fn take(&mut self, what: &'static str, n: usize) -> Result<&'a [u8], WireError> {
        let available = self.bytes.len() - self.pos;
        if n > available {
            return Err(WireError::Truncated {
                offset: self.pos,
                what,
                needed: n,
                available,
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    pub fn array<const K: usize>(&mut self, what: &'static str) -> Result<[u8; K], WireError> {
        let mut out = [0u8; K];
        out.copy_from_slice(self.take(what, K)?);
        Ok(out)
    }

    pub fn u8(&mut self, what: &'static str) -> Result<u8, WireError> {
        Ok(self.array::<1>(what)?[0])
    }

    pub fn u16(&mut self, what: &'static str) -> Result<u16, WireError> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }

    pub fn u32(&mut self, what: &'static str) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub fn f64(&mut self, what: &'static str) -> Result<f64, WireError> {
        Ok(f64::from_bits(u64::from_le_bytes(self.array(what)?)))
    }

    /// A byte that must be at most `max` (a reserved byte: 0; a flag: 1).
    pub fn flag(
        &mut self,
        what: &'static str,
        max: u8,
        allowed: &'static str,
    ) -> Result<u8, WireError> {
        let offset = self.pos;
        let found = self.u8(what)?;
        if found > max {
            return Err(WireError::InvalidByte {
                offset,
                what,
                found,
                allowed,
            });
        }
        Ok(found)
    }

    /// A level byte, checked against the top of the chain.
    pub fn level(&mut self, params: &Params) -> Result<usize, WireError> {
        let offset = self.pos;
        let level = self.u8("level")? as usize;
        if level > params.max_level() {
            return Err(WireError::LevelOutOfRange {
                offset,
                level,
                max: params.max_level(),
            });
        }
        Ok(level)
    }

    /// A scale, checked finite and in [1, Q_ℓ) (the engine's own range).
    pub fn scale(&mut self, params: &Params, level: usize) -> Result<f64, WireError> {
        let offset = self.pos;
        let scale = self.f64("scale")?;
        let max_log2 = params.log_q_at(level);
        if scale.is_finite() && scale >= 1.0 && scale.log2() < max_log2 {
            Ok(scale)
        } else {
            Err(WireError::ScaleOutOfRange {
                offset,
                scale,
                level,
                max_log2,
            })
        }
    }

    /// A packed polynomial over `moduli`; every residue must be < its modulus.
    pub fn poly(
        &mut self,
        poly: &'static str,
        moduli: &[Modulus],
        n: usize,
    ) -> Result<RnsPoly<Ntt>, WireError> {
        let mut out = RnsPoly::<Ntt>::zero(n, moduli.len());
        for (limb, (dst, m)) in out.data.chunks_exact_mut(n.max(1)).zip(moduli).enumerate() {
            let start = self.pos;
            let src = self.take(poly, limb_len(m, n))?;
            unpack_limb(src, m, dst).map_err(|e| match e {
                Unpack::TooLarge { index, value } => WireError::CoefficientOutOfRange {
                    offset: start + index * limb_bits(m) as usize / 8,
                    poly,
                    limb,
                    index,
                    value,
                    modulus: m.value(),
                },
                Unpack::Padding => WireError::NonZeroPadding {
                    offset: start + src.len().saturating_sub(1),
                    poly,
                    limb,
                },
            })?;
        }
        Ok(out)
    }

    /// Succeeds only if the whole buffer was consumed.
    pub fn finish(self) -> Result<(), WireError> {
        let extra = self.bytes.len() - self.pos;
        if extra == 0 {
            Ok(())
        } else {
            Err(WireError::TrailingBytes {
                offset: self.pos,
                extra,
                kind: self.kind,
            })
        }
    }
}

enum Unpack {
    TooLarge { index: usize, value: u64 },
    Padding,
}

/// Unpacks `dst.len()` residues of ⌈log2 q⌉ bits from `src` (exactly
/// `limb_len` bytes), rejecting residues ≥ q and non-zero padding.
fn unpack_limb(src: &[u8], m: &Modulus, dst: &mut [u64]) -> Result<(), Unpack> {
    let bits = limb_bits(m);
    let mask = (1u128 << bits) - 1;
    let (mut acc, mut have, mut pos) = (0u128, 0u32, 0usize);
    for (index, d) in dst.iter_mut().enumerate() {
        while have < bits {
            // A whole word when 8 bytes remain, else one byte; src holds
            // ⌈n·bits/8⌉ bytes, so a short slice is reported as bad padding
            // rather than trusted.
            if let Some(word) = src.get(pos..pos + 8) {
                let word: [u8; 8] = word.try_into().unwrap_or([0; 8]); // length is 8 by construction
                acc |= (u64::from_le_bytes(word) as u128) << have;
                pos += 8;
                have += 64;
            } else if let Some(&b) = src.get(pos) {
                acc |= (b as u128) << have;
                pos += 1;
                have += 8;
            } else {
                return Err(Unpack::Padding);
            }
        }
        let value = (acc & mask) as u64;
        acc >>= bits;
        have -= bits;
        if value >= m.value() {
            return Err(Unpack::TooLarge { index, value });
        }
        *d = value;
    }
    if acc != 0 || pos != src.len() {
        return Err(Unpack::Padding);
    }
    Ok(())
}
