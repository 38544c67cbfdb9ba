//! The byte-level machinery shared by every wire object: the 16-byte
//! header, little-endian scalars, and RNS polynomials bit-packed limb by
//! limb (each residue of limb i in ⌈log2 q_i⌉ bits, LSB first).

use super::error::{ObjectKind, WireError};
use crate::ckks::Params;
use crate::math::modular::Modulus;
use crate::math::poly::{Ntt, RnsPoly};
use crate::math::words::Words;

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
        // Decoded straight into 64-byte aligned storage.
        let (mut data, off) = Words::padded_vec(n * moduli.len());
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
        RnsPoly::from_padded(n.max(1), data, off).ok_or(WireError::Truncated {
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

/// Appends the `n` residues of one packed limb (exactly [`limb_len`]
/// bytes) to `dst`, checking each is below its modulus and the padding bits
/// are zero. Residue j is read as one unaligned 16-byte window at byte
/// ⌊j·b/8⌋ (every read independent, so the loop pipelines); the last few,
/// whose window would pass the end, from a zero-padded copy of the tail.
fn unpack_limb(src: &[u8], m: &Modulus, n: usize, dst: &mut Vec<u64>) -> Result<(), Unpack> {
    let bits = limb_bits(m) as usize;
    let mask = (1u64 << bits) - 1;
    if src.len() != (n * bits).div_ceil(8) {
        return Err(Unpack::Padding);
    }
    let window = |bytes: &[u8], bit: usize| {
        let b = bit / 8;
        let w: [u8; 16] = bytes[b..b + 16].try_into().unwrap_or([0; 16]); // 16 bytes by construction
        (u128::from_le_bytes(w) >> (bit % 8)) as u64 & mask
    };
    // Residues whose window lies inside src: ⌊j·b/8⌋ + 16 ≤ len.
    let inside = if src.len() >= 16 {
        ((src.len() - 16) * 8 / bits + 1).min(n)
    } else {
        0
    };
    let start = dst.len();
    dst.extend((0..inside).map(|j| window(src, j * bits)));
    // The tail, from a copy with 16 zero bytes after it.
    let from = inside * bits / 8;
    let mut tail = vec![0u8; src.len() - from + 16];
    tail[..src.len() - from].copy_from_slice(&src[from..]);
    dst.extend((inside..n).map(|j| window(&tail, j * bits - from * 8)));
    if let Some(index) = dst[start..].iter().position(|&v| v >= m.value()) {
        return Err(Unpack::TooLarge {
            index,
            value: dst[start + index],
        });
    }
    // The bits after the last residue, up to the byte boundary, must be 0.
    let used = n * bits;
    if !used.is_multiple_of(8) && src.last().is_some_and(|&b| b >> (used % 8) != 0) {
        return Err(Unpack::Padding);
    }
    Ok(())
}

/// Appends the residues packed in `bits` bits each, LSB first, as `len` =
/// ⌈n·bits/8⌉ bytes.
///
/// 64 residues fill exactly `bits` words, so the limb splits into blocks
/// that start on word boundaries and share one schedule: output word k of a
/// block starts inside residue j_k at bit r_k and takes its bits from
/// residues j_k, j_k + 1, … (three at most once bits ≥ 32). Every word is then computed from
/// independent loads (OR-ing residues into shared words instead chains
/// store-to-load forwarding through memory, three times slower).
fn pack_limb(limb: &[u64], bits: u32, len: usize, out: &mut Vec<u8>) {
    const BLOCK: usize = 64;
    let mask = (1u64 << bits) - 1;
    let bits = bits as usize;
    debug_assert_eq!(len, (limb.len() * bits).div_ceil(8));
    // (j_k, r_k) for the `bits` words of a block.
    let schedule: Vec<(usize, u32)> = (0..bits)
        .map(|k| (64 * k / bits, (64 * k % bits) as u32))
        .collect();
    // Exactly `len` bytes (a writer sized to its object never reallocates),
    // filled by fixed-size 8-byte stores.
    let start = out.len();
    out.resize(start + len, 0);
    let dst = &mut out[start..];
    // Zero residues past the block for the last words' lookahead (at most
    // 64/bits + 1 of them).
    let mut vals = [0u64; BLOCK + 33];
    for (b, block) in limb.chunks(BLOCK).enumerate() {
        if block.len() < BLOCK {
            vals.fill(0);
        }
        vals.iter_mut().zip(block).for_each(|(d, &v)| *d = v & mask);
        let bytes = (block.len() * bits).div_ceil(8);
        let block_dst = &mut dst[b * 8 * bits..][..bytes];
        let word = |&(j, r): &(usize, u32)| {
            // Residues j + 1, j + 2, … while they start inside the word
            // (one or two of them once bits ≥ 32).
            let (mut w, mut shift, mut t) = (vals[j] >> r, bits as u32 - r, j + 1);
            while shift < 64 {
                w |= vals[t] << shift;
                shift += bits as u32;
                t += 1;
            }
            w
        };
        let mut chunks = block_dst.chunks_exact_mut(8);
        for (c, at) in (&mut chunks).zip(&schedule) {
            c.copy_from_slice(&word(at).to_le_bytes());
        }
        let tail = chunks.into_remainder();
        if !tail.is_empty() {
            let last = word(&schedule[bytes / 8]).to_le_bytes();
            tail.copy_from_slice(&last[..tail.len()]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Residue j occupies bits [j·b, (j+1)·b) of the limb, LSB first, and
        /// unpacking gives the residues back.
        #[test]
        fn limbs_pack_bit_by_bit_and_round_trip(
            bits in 2u32..=62,
            raw in proptest::collection::vec(any::<u64>(), 0..700),
        ) {
            let q = Modulus::new((1u64 << bits) - 1).unwrap();
            let limb: Vec<u64> = raw.iter().map(|v| v % q.value()).collect();
            let len = limb_len(&q, limb.len());
            let mut out = vec![0xAB];
            pack_limb(&limb, bits, len, &mut out);
            prop_assert_eq!(out.len(), 1 + len);
            let bit = |k: usize| out[1 + k / 8] >> (k % 8) & 1;
            for (j, &v) in limb.iter().enumerate() {
                for i in 0..bits as usize {
                    prop_assert_eq!(bit(j * bits as usize + i) as u64, v >> i & 1);
                }
            }
            for k in limb.len() * bits as usize..len * 8 {
                prop_assert_eq!(bit(k), 0);
            }
            let mut back = Vec::new();
            prop_assert!(unpack_limb(&out[1..], &q, limb.len(), &mut back).is_ok());
            prop_assert_eq!(back, limb);
        }
    }
}
