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
            pack_limb(limb, limb_bits(m), limb_len(m, limb.len()), &mut self.buf);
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
        let mut data = Vec::with_capacity(n * moduli.len());
        for (limb, m) in moduli.iter().enumerate() {
            let start = self.pos;
            let src = self.take(poly, limb_len(m, n))?;
            unpack_limb(src, m, n, &mut data).map_err(|e| match e {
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
        RnsPoly::from_raw(n.max(1), data).ok_or(WireError::Truncated {
            offset: self.pos,
            what: poly,
            needed: 0,
            available: 0,
        })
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
/// Appends the `n` residues of one packed limb to `dst`, checking each is
/// below its modulus and the padding bits are zero.
fn unpack_limb(src: &[u8], m: &Modulus, n: usize, dst: &mut Vec<u64>) -> Result<(), Unpack> {
    let bits = limb_bits(m) as usize;
    let mask = (1u64 << bits) - 1;
    if src.len() != (n * bits).div_ceil(8) {
        return Err(Unpack::Padding);
    }
    for index in 0..n {
        // Residue i occupies bits [i·bits, (i+1)·bits): at most 9 bytes
        // from byte i·bits/8 (bits ≤ 62), read as one little-endian u128.
        let bit = index * bits;
        let (byte, shift) = (bit / 8, bit % 8);
        let word = match src.get(byte..byte + 16) {
            Some(w) => u128::from_le_bytes(w.try_into().unwrap_or([0; 16])), // 16 bytes by construction
            None => {
                let mut w = [0u8; 16];
                let tail = &src[byte.min(src.len())..];
                w[..tail.len()].copy_from_slice(tail);
                u128::from_le_bytes(w)
            }
        };
        let value = (word >> shift) as u64 & mask;
        if value >= m.value() {
            return Err(Unpack::TooLarge { index, value });
        }
        dst.push(value);
    }
    // The bits after the last residue, up to the byte boundary, must be 0.
    let used = n * bits;
    if !used.is_multiple_of(8) && src.last().is_some_and(|&b| b >> (used % 8) != 0) {
        return Err(Unpack::Padding);
    }
    Ok(())
}

/// Appends the residues packed in `bits` bits each, LSB first, as `len` =
/// ⌈n·bits/8⌉ bytes: each residue is OR-ed into the 64-bit words it spans.
fn pack_limb(limb: &[u64], bits: u32, len: usize, out: &mut Vec<u8>) {
    let bits = bits as usize;
    let mask = (1u64 << bits) - 1;
    let mut words = vec![0u64; (limb.len() * bits).div_ceil(64) + 1];
    for (i, &v) in limb.iter().enumerate() {
        let v = v & mask;
        let bit = i * bits;
        let (w, s) = (bit / 64, bit % 64);
        words[w] |= v << s;
        if s + bits > 64 {
            words[w + 1] |= v >> (64 - s);
        }
    }
    let whole = len / 8;
    for w in &words[..whole] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&words[whole].to_le_bytes()[..len - 8 * whole]);
}
