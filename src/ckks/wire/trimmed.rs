//! The trimmed wire forms (kinds 8 and 9): each coefficient of c0 (and of
//! c1 for a full ciphertext) as the exact integer x ∈ [0, Q_ℓ) (CRT),
//! rounded to a multiple of 2^k and sent as its high ⌈log2 Q_ℓ⌉ − k bits.
//! The rounding error lies below the ciphertext's noise when k is chosen by
//! [`Trim::for_budget`]; see docs/wire-format.md for the layout.

use super::codec::{HEADER_LEN, Reader, Writer};
use super::error::{ObjectKind, WireError};
use crate::ckks::ciphertext::{check_fingerprint, check_level};
use crate::ckks::{Ciphertext, CkksError, Params, SeededCiphertext, Trim, TrimmedReply};
use crate::math::modular::{Modulus, ShoupConst};
use crate::math::poly::{Coeff, RnsPoly};

/// Largest trim the format carries (the trim fields are bytes).
const MAX_TRIM_FIELD: u32 = u8::MAX as u32;

/// Exact integers modulo Q_ℓ = q_0···q_ℓ from their residues and back, as
/// little-endian 64-bit words (Garner's mixed radix, then Horner).
struct Crt<'a> {
    moduli: &'a [Modulus],
    /// inv[i][j] = q_j^{-1} mod q_i for j < i.
    inv: Vec<Vec<ShoupConst>>,
    /// Q_ℓ.
    q: Vec<u64>,
    /// Bit length of Q_ℓ (= ⌈log2 Q_ℓ⌉: Q_ℓ is odd, never a power of two).
    bits: u32,
    /// Words of a working integer: bits + 1 (the rounding carry) fit.
    words: usize,
}

impl<'a> Crt<'a> {
    fn new(moduli: &'a [Modulus]) -> Self {
        let inv = moduli
            .iter()
            .enumerate()
            .map(|(i, mi)| {
                moduli[..i]
                    .iter()
                    // Distinct primes (checked by Params::new): always invertible.
                    .map(|mj| mi.shoup(mi.inv(mi.reduce(mj.value())).unwrap_or(0)))
                    .collect()
            })
            .collect();
        let mut q = vec![1u64];
        for m in moduli {
            let carry = mul_add(&mut q, m.value(), 0);
            if carry != 0 {
                q.push(carry);
            }
        }
        let bits = bit_len(&q);
        let words = bits as usize / 64 + 1;
        q.resize(words, 0);
        Crt {
            moduli,
            inv,
            q,
            bits,
            words,
        }
    }

    /// Garner's digits, in place: `data` holds the residues of n integers
    /// limb-major (limb i: n residues mod q_i) and receives their digits
    /// v_i < q_i with x = v_0 + q_0·(v_1 + q_1·(…)). One pass per (i, j)
    /// over every coefficient, so the steps of different coefficients
    /// overlap.
    fn mixed_radix(&self, data: &mut [u64], n: usize) {
        for (i, mi) in self.moduli.iter().enumerate().skip(1) {
            let (lower, rest) = data.split_at_mut(i * n);
            let t = &mut rest[..n];
            for (dj, &w) in lower.chunks_exact(n).zip(&self.inv[i]) {
                for (t, &v) in t.iter_mut().zip(dj) {
                    *t = mi.mul_shoup(mi.sub(*t, mi.reduce(v)), w);
                }
            }
        }
    }

    /// x from its digits (`digit(i)` = v_i), into `out` (`words` long).
    fn horner(&self, digit: impl Fn(usize) -> u64, out: &mut [u64]) {
        out.fill(0);
        for (i, m) in self.moduli.iter().enumerate().rev() {
            mul_add(out, m.value(), digit(i)); // < Q: nothing carried out
        }
    }

    /// [`Crt::horner`] for Q < 2^127, as a u128.
    fn horner128(&self, digit: impl Fn(usize) -> u64) -> u128 {
        let mut x = 0u128;
        for (i, m) in self.moduli.iter().enumerate().rev() {
            x = x * m.value() as u128 + digit(i) as u128; // < Q < 2^127
        }
        x
    }
}

/// The first two words as a u128.
fn words_to_u128(x: &[u64]) -> u128 {
    x.first().copied().unwrap_or(0) as u128 | (x.get(1).copied().unwrap_or(0) as u128) << 64
}

/// x ← x·m + a; returns the word carried out of x.
fn mul_add(x: &mut [u64], m: u64, a: u64) -> u64 {
    let mut carry = a as u128;
    for w in x.iter_mut() {
        let t = *w as u128 * m as u128 + carry;
        *w = t as u64;
        carry = t >> 64;
    }
    carry as u64
}

/// Bit length of a little-endian integer.
fn bit_len(x: &[u64]) -> u32 {
    x.iter()
        .rposition(|&w| w != 0)
        .map_or(0, |i| 64 * i as u32 + 64 - x[i].leading_zeros())
}

/// x >> k into `out` (same length as x).
fn shr(x: &[u64], k: u32, out: &mut [u64]) {
    let (w, b) = ((k / 64) as usize, k % 64);
    for (i, o) in out.iter_mut().enumerate() {
        let lo = x.get(i + w).copied().unwrap_or(0);
        let hi = x.get(i + w + 1).copied().unwrap_or(0);
        *o = if b == 0 { lo } else { lo >> b | hi << (64 - b) };
    }
}

/// x += 2^bit (x has room for the carry).
fn add_pow2(x: &mut [u64], bit: u32) {
    let mut i = (bit / 64) as usize;
    let mut add = 1u64 << (bit % 64);
    while add != 0 && i < x.len() {
        let (s, c) = x[i].overflowing_add(add);
        x[i] = s;
        add = c as u64;
        i += 1;
    }
}

/// ⌈log2 Q_ℓ⌉: the bits of one untrimmed coefficient at `level` (`None`
/// above the top of the chain).
fn level_bits(params: &Params, level: usize) -> Option<u32> {
    (level <= params.max_level()).then(|| Crt::new(params.q_moduli(level)).bits)
}

/// The largest trim the format accepts at `level`: every coefficient keeps
/// at least one bit, and the field is a byte (0 at a level that does not
/// exist).
pub(crate) fn max_trim(params: &Params, level: usize) -> u32 {
    level_bits(params, level).map_or(0, |b| (b - 1).min(MAX_TRIM_FIELD))
}

/// Bytes of the trimmed polynomials with these trims at `level`; `None`
/// for a level that does not exist or a trim above [`max_trim`].
fn polys_len(params: &Params, level: usize, trims: &[u32]) -> Option<usize> {
    let bits = level_bits(params, level)?;
    let max = max_trim(params, level);
    trims
        .iter()
        .map(|&k| (k <= max).then(|| packed_len(params, bits, k)))
        .sum()
}

/// Bytes of one trimmed polynomial: N·(⌈log2 Q_ℓ⌉ − k) bits (a whole number
/// of bytes: N ≥ 16, so there is never padding to check).
fn packed_len(params: &Params, bits: u32, k: u32) -> usize {
    params.n() * (bits - k) as usize / 8
}

/// Writes the N coefficients of `coeff` (coefficient form over
/// q_0..q_ℓ), each rounded to a multiple of 2^k, as their quotients by 2^k
/// in ⌈log2 Q_ℓ⌉ − k bits, LSB first. Ranges of eight coefficients (a whole
/// number of bytes) and more are written on the worker pool and joined in
/// order.
fn write_trimmed(crt: &Crt<'_>, params: &Params, coeff: &RnsPoly<Coeff>, k: u32) -> Vec<u8> {
    let n = params.n();
    // Largest quotient whose multiple stays below Q: ⌊(Q − 1)/2^k⌋.
    let mut q_minus_1 = crt.q.clone();
    q_minus_1[0] -= 1; // Q is odd
    let mut y_max = vec![0u64; crt.words];
    shr(&q_minus_1, k, &mut y_max);
    let limbs = crt.moduli.len();
    let pieces = crate::math::par::map_ranges(n, 8, |range| {
        // This range's residues, limb-major, turned into Garner's digits.
        let len = range.len();
        let mut digits = vec![0u64; limbs * len];
        for (d, i) in digits.chunks_exact_mut(len.max(1)).zip(0..limbs) {
            d.copy_from_slice(&coeff.limb(i)[range.clone()]);
        }
        crt.mixed_radix(&mut digits, len);
        write_range(crt, &digits, len, k, &y_max)
    });
    let mut out = Vec::with_capacity(packed_len(params, crt.bits, k));
    pieces.iter().for_each(|p| out.extend_from_slice(p));
    out
}

/// The packed quotients of `len` coefficients given by their Garner digits
/// (limb-major), as in [`write_trimmed`].
fn write_range(crt: &Crt<'_>, digits: &[u64], len: usize, k: u32, y_max: &[u64]) -> Vec<u8> {
    let width = crt.bits - k;
    let mut bits = BitWriter::new(len * width as usize / 8 + 8);
    let (mut x, mut y) = (vec![0u64; crt.words], vec![0u64; crt.words]);
    // Q < 2^127 (the low levels a downlink uses): the same steps in u128.
    let small = (crt.words <= 2).then(|| words_to_u128(y_max));
    for j in 0..len {
        let digit = |i: usize| digits[i * len + j];
        if let Some(y_max) = small {
            let x = crt.horner128(digit);
            let y = if k > 0 { (x + (1 << (k - 1))) >> k } else { x };
            let y = if y > y_max { 0 } else { y };
            if width <= 64 {
                bits.put64(y as u64, width);
            } else {
                bits.put64(y as u64, 64);
                bits.put64((y >> 64) as u64, width - 64);
            }
            continue;
        }
        crt.horner(digit, &mut x);
        if k > 0 {
            add_pow2(&mut x, k - 1);
        }
        shr(&x, k, &mut y);
        // x within 2^(k−1) below Q rounds up to Q ≡ 0: send 0 (the same
        // error, and the quotient stays canonical).
        if greater(&y, y_max) {
            y.fill(0);
        }
        bits.put(&y, width);
    }
    bits.finish()
}

/// a > b for little-endian integers of equal length.
fn greater(a: &[u64], b: &[u64]) -> bool {
    for (x, y) in a.iter().zip(b).rev() {
        if x != y {
            return x > y;
        }
    }
    false
}

/// LSB-first bit stream into an exactly sized buffer.
struct BitWriter {
    out: Vec<u8>,
    acc: u128,
    fill: u32,
}

impl BitWriter {
    fn new(len: usize) -> Self {
        BitWriter {
            out: Vec::with_capacity(len),
            acc: 0,
            fill: 0,
        }
    }

    /// The low `width` bits of the integer `x`.
    fn put(&mut self, x: &[u64], width: u32) {
        let mut left = width;
        for &w in x {
            if left == 0 {
                break;
            }
            let take = left.min(64);
            self.put64(w, take);
            left -= take;
        }
    }

    /// The low `take` ≤ 64 bits of `w`.
    #[inline]
    fn put64(&mut self, w: u64, take: u32) {
        let v = if take == 64 {
            w
        } else {
            w & ((1u64 << take) - 1)
        };
        // fill < 64 here, so v << fill fits the accumulator.
        self.acc |= (v as u128) << self.fill;
        self.fill += take;
        if self.fill >= 64 {
            self.out.extend_from_slice(&(self.acc as u64).to_le_bytes());
            self.acc >>= 64;
            self.fill -= 64;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        let tail = self.fill.div_ceil(8) as usize;
        self.out
            .extend_from_slice(&(self.acc as u64).to_le_bytes()[..tail]);
        self.out
    }
}

/// Reads a polynomial written by [`write_trimmed`]: every quotient y must
/// satisfy y·2^k < Q; the coefficient is y·2^k, reduced modulo each prime
/// (coefficient form: the caller transforms what it multiplies). `src`
/// holds its packed bytes, which start at byte `start` of the object.
fn read_trimmed(
    src: &[u8],
    start: usize,
    poly: &'static str,
    crt: &Crt<'_>,
    params: &Params,
    k: u32,
) -> Result<RnsPoly<Coeff>, WireError> {
    let n = params.n();
    let width = crt.bits - k;
    let mut q_minus_1 = crt.q.clone();
    q_minus_1[0] -= 1;
    let mut y_max = vec![0u64; crt.words];
    shr(&q_minus_1, k, &mut y_max);
    let pow2: Vec<ShoupConst> = crt
        .moduli
        .iter()
        .map(|m| m.shoup(m.pow(2, k as u64)))
        .collect();
    let limbs = crt.moduli.len();
    let mut coeff = RnsPoly::<Coeff>::for_overwrite(n, limbs);
    let out_of_range = |j: usize| WireError::TrimmedCoefficientOutOfRange {
        offset: start + j * width as usize / 8,
        poly,
        index: j,
        trim: k,
    };
    // The quotients of each range of coefficients, then each limb's
    // residues, on the pool; the first range's error is the first
    // coefficient out of range.
    if width <= 120 && crt.words <= 2 {
        // Each quotient inside one 16-byte window (a copy padded with 16
        // zero bytes serves the last ones).
        let y_max = words_to_u128(&y_max);
        let mut padded = src.to_vec();
        padded.resize(src.len() + 16, 0);
        let mask = (1u128 << width) - 1;
        let parts = crate::math::par::map_ranges(n, 8, |range| {
            let mut out = Vec::with_capacity(range.len());
            for j in range {
                let bit = j * width as usize;
                let w: [u8; 16] = padded[bit / 8..bit / 8 + 16].try_into().unwrap_or([0; 16]);
                let y = (u128::from_le_bytes(w) >> (bit % 8)) & mask;
                if y > y_max {
                    return Err(out_of_range(j));
                }
                out.push(y);
            }
            Ok(out)
        });
        let mut ys = Vec::with_capacity(n);
        for part in parts {
            ys.extend_from_slice(&part?);
        }
        crate::math::par::for_each_limb(&mut coeff.data[..limbs * n], n, |i, limb| {
            let m = &crt.moduli[i];
            for (c, &y) in limb.iter_mut().zip(&ys) {
                *c = m.mul_shoup(m.reduce_u128(y), pow2[i]);
            }
        });
        return Ok(coeff);
    }
    let words = crt.words;
    let parts = crate::math::par::map_ranges(n, 8, |range| {
        let mut out = vec![0u64; range.len() * words];
        for (j, y) in range.zip(out.chunks_exact_mut(words)) {
            get_bits(src, j * width as usize, width, y);
            if greater(y, &y_max) {
                return Err(out_of_range(j));
            }
        }
        Ok(out)
    });
    let mut ys = Vec::with_capacity(n * words);
    for part in parts {
        ys.extend_from_slice(&part?);
    }
    crate::math::par::for_each_limb(&mut coeff.data[..limbs * n], n, |i, limb| {
        let m = &crt.moduli[i];
        for (c, y) in limb.iter_mut().zip(ys.chunks_exact(words)) {
            let rem = y.iter().rev().fold(0u64, |acc, &w| {
                m.reduce_u128((acc as u128) << 64 | w as u128)
            });
            *c = m.mul_shoup(rem, pow2[i]);
        }
    });
    Ok(coeff)
}

/// Bits [at, at + width) of `src` (LSB first) into `out`, zero-extended;
/// read in pieces of at most 56 bits (one unaligned 8-byte load each).
fn get_bits(src: &[u8], at: usize, width: u32, out: &mut [u64]) {
    out.fill(0);
    let mut b = 0usize;
    while b < width as usize {
        let take = (width as usize - b).min(56);
        let bit = at + b;
        let byte = bit / 8;
        let mut w = [0u8; 8];
        let avail = src.len().saturating_sub(byte).min(8);
        w[..avail].copy_from_slice(&src[byte..byte + avail]);
        let v = (u64::from_le_bytes(w) >> (bit % 8)) & ((1u64 << take) - 1);
        out[b / 64] |= v << (b % 64);
        if b % 64 + take > 64 {
            out[b / 64 + 1] |= v >> (64 - b % 64);
        }
        b += take;
    }
}

/// `Err` unless `trim` fits `level` (the encoder's check; the decoder
/// reports the offset instead).
fn check_trim(
    params: &Params,
    level: usize,
    poly: &'static str,
    bits: u32,
) -> Result<(), CkksError> {
    let max = max_trim(params, level);
    if bits <= max {
        Ok(())
    } else {
        Err(CkksError::TrimOutOfRange { poly, bits, max })
    }
}

/// A trim byte, checked against the level.
fn read_trim(
    r: &mut Reader<'_>,
    params: &Params,
    level: usize,
    poly: &'static str,
) -> Result<u32, WireError> {
    let offset = r.pos();
    let bits = r.u8("trim bits")? as u32;
    let max = max_trim(params, level);
    if bits > max {
        return Err(WireError::TrimOutOfRange {
            offset,
            poly,
            bits,
            max,
        });
    }
    Ok(bits)
}

/// The trimmed form (kind 8) of a relinearized ciphertext of `params` at
/// `level` and `scale` whose two parts in coefficient form the closures
/// give (computed on the worker pool, side by side).
pub(crate) fn trimmed_bytes(
    params: &Params,
    level: usize,
    scale: f64,
    parts: [impl FnOnce() -> RnsPoly<Coeff> + Send; 2],
    trim: Trim,
) -> Result<Vec<u8>, CkksError> {
    check_trim(params, level, "c0", trim.c0_bits)?;
    check_trim(params, level, "c1", trim.c1_bits)?;
    let len = Ciphertext::trimmed_len(params, level, trim).unwrap_or(0); // checked above
    let mut w = Writer::new(ObjectKind::TrimmedCiphertext, params.fingerprint(), len);
    w.u8(level as u8);
    w.f64(scale);
    w.u8(trim.c0_bits as u8);
    w.u8(trim.c1_bits as u8);
    let crt = Crt::new(params.q_moduli(level));
    let [c0, c1] = parts;
    let write = |part: RnsPoly<Coeff>, k: u32| write_trimmed(&crt, params, &part, k);
    let (c0, c1) =
        crate::math::par::join(|| write(c0(), trim.c0_bits), || write(c1(), trim.c1_bits));
    w.bytes(&c0);
    w.bytes(&c1);
    Ok(w.finish())
}

/// level + scale + two trim bytes (kind 8) / one trim byte + seed (kind 9).
const META_LEN: usize = 1 + 8;

impl Ciphertext {
    /// The trimmed wire form (kind 8, docs/wire-format.md): c0 and c1 with
    /// the low `trim.c0_bits` / `trim.c1_bits` bits of every coefficient
    /// rounded away, which adds [`Trim::added_error`] to the decryption.
    /// Only relinearized (degree-1) ciphertexts of `params`.
    pub fn to_trimmed_bytes(&self, params: &Params, trim: Trim) -> Result<Vec<u8>, CkksError> {
        check_fingerprint(params, self.fingerprint)?;
        check_level(params, self.level)?;
        if self.degree() != 1 {
            return Err(CkksError::Degree {
                op: "to_trimmed_bytes",
                degree: self.degree(),
            });
        }
        let plans = params.q_plans(self.level);
        let part = |i: usize| move || self.parts[i].clone().into_coeff(plans);
        trimmed_bytes(params, self.level, self.scale, [part(0), part(1)], trim)
    }

    /// Length of [`Ciphertext::to_trimmed_bytes`] at `level`, without
    /// encoding: 27 + N·(2·⌈log2 Q_ℓ⌉ − c0_bits − c1_bits)/8; `None` for a
    /// level that does not exist or a trim above [`Trim::max_bits`].
    pub fn trimmed_len(params: &Params, level: usize, trim: Trim) -> Option<usize> {
        let polys = polys_len(params, level, &[trim.c0_bits, trim.c1_bits])?;
        Some(HEADER_LEN + META_LEN + 2 + polys)
    }

    /// Reads [`Ciphertext::to_trimmed_bytes`], validating every field (never
    /// panics); returns the ciphertext (coefficients y·2^k) and its trim.
    pub fn from_trimmed_bytes(
        params: &Params,
        bytes: &[u8],
    ) -> Result<(Ciphertext, Trim), WireError> {
        let (reply, trim) = TrimmedReply::from_trimmed_bytes(params, bytes)?;
        Ok((reply.into_ciphertext(params), trim))
    }
}

impl TrimmedReply {
    /// Reads [`Ciphertext::to_trimmed_bytes`] as [`Ciphertext::from_trimmed_bytes`]
    /// does, leaving c0 in coefficient form for the decryption; returns the
    /// reply and its trim.
    pub fn from_trimmed_bytes(
        params: &Params,
        bytes: &[u8],
    ) -> Result<(TrimmedReply, Trim), WireError> {
        let mut r = Reader::open(params, bytes, ObjectKind::TrimmedCiphertext)?;
        let level = r.level(params)?;
        let scale = r.scale(params, level)?;
        let c0_bits = read_trim(&mut r, params, level, "c0")?;
        let c1_bits = read_trim(&mut r, params, level, "c1")?;
        let crt = Crt::new(params.q_moduli(level));
        let (at0, src0) = (
            r.pos(),
            r.take("c0", packed_len(params, crt.bits, c0_bits))?,
        );
        let read0 = || read_trimmed(src0, at0, "c0", &crt, params, c0_bits);
        let (at1, src1) = match r.take("c1", packed_len(params, crt.bits, c1_bits)) {
            Ok(src1) => (r.pos() - src1.len(), src1),
            // c0's own errors come first, as in reading order.
            Err(e) => return Err(read0().err().unwrap_or(e)),
        };
        let (c0, c1) = crate::math::par::join(read0, || {
            read_trimmed(src1, at1, "c1", &crt, params, c1_bits)
                .map(|c1| c1.into_ntt(params.q_plans(level)))
        });
        let (c0, c1) = (c0?, c1?);
        r.finish()?;
        let reply = TrimmedReply {
            c0,
            c1,
            level,
            scale,
            fingerprint: params.fingerprint(),
        };
        Ok((reply, Trim { c0_bits, c1_bits }))
    }
}

impl SeededCiphertext {
    /// The trimmed seeded form (kind 9): c0 with the low `c0_bits` bits of
    /// every coefficient rounded away, c1 still its 32-byte seed. Adds
    /// [`Trim::added_error`] of `Trim { c0_bits, c1_bits: 0 }`.
    pub fn to_trimmed_bytes(&self, params: &Params, c0_bits: u32) -> Result<Vec<u8>, CkksError> {
        check_fingerprint(params, self.fingerprint)?;
        check_level(params, self.level)?;
        check_trim(params, self.level, "c0", c0_bits)?;
        let len = SeededCiphertext::trimmed_len(params, self.level, c0_bits).unwrap_or(0); // checked above
        let mut w = Writer::new(ObjectKind::TrimmedSeededCiphertext, self.fingerprint, len);
        w.u8(self.level as u8);
        w.f64(self.scale);
        w.u8(c0_bits as u8);
        w.bytes(&self.seed);
        let crt = Crt::new(params.q_moduli(self.level));
        let c0 = self.c0.clone().into_coeff(params.q_plans(self.level));
        w.bytes(&write_trimmed(&crt, params, &c0, c0_bits));
        Ok(w.finish())
    }

    /// Length of [`SeededCiphertext::to_trimmed_bytes`] at `level`, without
    /// encoding: 58 + N·(⌈log2 Q_ℓ⌉ − c0_bits)/8; `None` for a level that
    /// does not exist or a trim above [`Trim::max_bits`].
    pub fn trimmed_len(params: &Params, level: usize, c0_bits: u32) -> Option<usize> {
        Some(HEADER_LEN + META_LEN + 1 + 32 + polys_len(params, level, &[c0_bits])?)
    }

    /// Reads [`SeededCiphertext::to_trimmed_bytes`], validating every field
    /// (never panics); returns the seeded ciphertext and its c0 trim.
    pub fn from_trimmed_bytes(
        params: &Params,
        bytes: &[u8],
    ) -> Result<(SeededCiphertext, u32), WireError> {
        let mut r = Reader::open(params, bytes, ObjectKind::TrimmedSeededCiphertext)?;
        let level = r.level(params)?;
        let scale = r.scale(params, level)?;
        let c0_bits = read_trim(&mut r, params, level, "c0")?;
        let seed = r.array::<32>("seed")?;
        let crt = Crt::new(params.q_moduli(level));
        let at = r.pos();
        let src = r.take("c0", packed_len(params, crt.bits, c0_bits))?;
        let c0 =
            read_trimmed(src, at, "c0", &crt, params, c0_bits)?.into_ntt(params.q_plans(level));
        r.finish()?;
        let ct = SeededCiphertext {
            c0,
            seed,
            level,
            scale,
            fingerprint: params.fingerprint(),
        };
        Ok((ct, c0_bits))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::primes::ntt_primes;
    use proptest::prelude::*;

    proptest! {
        /// The lift is the exact CRT integer: checked against i128 on a
        /// 50 + 40 + 30-bit basis.
        #[test]
        fn crt_lift_is_exact(x in 0u128..(1u128 << 119)) {
            let moduli: Vec<Modulus> = [50, 40, 30]
                .iter()
                .map(|&b| Modulus::new(ntt_primes(b, 16, 1, &[]).unwrap()[0]).unwrap())
                .collect();
            let crt = Crt::new(&moduli);
            let q: u128 = moduli.iter().map(|m| m.value() as u128).product();
            let x = x % q;
            let r: Vec<u64> = moduli.iter().map(|m| (x % m.value() as u128) as u64).collect();
            let (mut digits, mut out) = (r.clone(), vec![0; crt.words]);
            crt.mixed_radix(&mut digits, 1);
            crt.horner(|i| digits[i], &mut out);
            prop_assert_eq!(crt.horner128(|i| digits[i]), x);
            prop_assert_eq!(out[0] as u128 | (out[1] as u128) << 64, x);
            prop_assert!(out[2..].iter().all(|&w| w == 0));
            prop_assert_eq!(crt.bits, 128 - q.leading_zeros());
        }

        /// Bits written by BitWriter read back by get_bits at any width.
        #[test]
        fn bit_stream_round_trips(width in 1u32..=200, vals in proptest::collection::vec(any::<[u64; 4]>(), 1..20)) {
            let mask = |v: &[u64; 4]| {
                let mut v = *v;
                for (i, w) in v.iter_mut().enumerate() {
                    let lo = 64 * i as u32;
                    if width <= lo { *w = 0 } else if width < lo + 64 { *w &= (1u64 << (width - lo)) - 1 }
                }
                v
            };
            let mut bw = BitWriter::new(0);
            for v in &vals { bw.put(&mask(v), width); }
            let out = bw.finish();
            prop_assert_eq!(out.len(), (vals.len() * width as usize).div_ceil(8));
            let mut got = [0u64; 4];
            for (j, v) in vals.iter().enumerate() {
                get_bits(&out, j * width as usize, width, &mut got);
                prop_assert_eq!(got, mask(v));
            }
        }
    }
}
