//! The ChaCha keystream behind the samplers, sixteen blocks per call: one
//! AVX-512 register per state word (lane i = block i) when the CPU has it,
//! else a portable word-major kernel (compiled again for AVX2 on x86-64).
//!
//! The stream is bit-identical to rand_chacha's `ChaCha{8,12,20}Rng` from
//! the same seed (key = seed, 64-bit block counter from 0 in words 12–13,
//! stream id 0 in words 14–15), and every call consumes whole 32-bit words
//! as rand's `BlockRng` does. That is what lets a plant and a cloud on
//! different CPUs or builds expand a seed to the same polynomial.

use zeroize::Zeroize;

/// Blocks per kernel call.
const BLOCKS: usize = 16;
/// Bytes per kernel call.
const BUF: usize = 64 * BLOCKS;
/// 32-bit words per kernel call.
const WORDS: usize = BUF / 4;
/// "expand 32-byte k".
const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];

/// ChaCha with `ROUNDS` rounds (8, 12 or 20) as a random byte stream.
///
/// Output is the keystream read as little-endian 32-bit words, in order:
/// `fill_bytes` takes ⌈len/4⌉ words (the unused bytes of a last partial word
/// are dropped), `next_u32` one, `next_u64` two (low word first) — exactly
/// rand_chacha's consumption, so any mix of calls matches it byte for byte.
pub struct ChaChaRng<const ROUNDS: usize> {
    core: Core<ROUNDS>,
    /// The last kernel output; words from `word` on are unread.
    buf: [u8; BUF],
    word: usize,
}

/// Key and position: what the kernel needs.
struct Core<const ROUNDS: usize> {
    key: [u32; 8],
    /// Counter of the first block the next kernel call produces.
    block: u64,
    kernel: Kernel,
}

/// Which kernel runs: the widest this CPU has, or the portable one forced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kernel {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The widest kernel the SIMD class in force allows.
    fn fastest() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if super::simd::avx512_available() {
                return Kernel::Avx512;
            }
            if super::simd::avx2_available() {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    }
}

/// ChaCha12: the seed expansion of uniform ciphertext parts.
pub type ChaCha12 = ChaChaRng<12>;
/// ChaCha20: secrets, errors and fresh seeds.
pub type ChaCha20 = ChaChaRng<20>;

impl<const ROUNDS: usize> ChaChaRng<ROUNDS> {
    /// The stream keyed by `seed`, on the fastest kernel this CPU runs.
    pub fn from_seed(seed: [u8; 32]) -> Self {
        Self::with_kernel(seed, Kernel::fastest())
    }

    /// The same stream on the portable kernel whatever the CPU: for
    /// benchmarks against the SIMD kernels.
    pub fn from_seed_portable(seed: [u8; 32]) -> Self {
        Self::with_kernel(seed, Kernel::Portable)
    }

    fn with_kernel(seed: [u8; 32], kernel: Kernel) -> Self {
        const {
            assert!(
                ROUNDS > 0 && ROUNDS.is_multiple_of(2),
                "ChaCha runs double rounds"
            )
        };
        let mut key = [0u32; 8];
        for (k, b) in key.iter_mut().zip(seed.chunks_exact(4)) {
            *k = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
        ChaChaRng {
            core: Core {
                key,
                block: 0,
                kernel,
            },
            buf: [0; BUF],
            word: WORDS,
        }
    }

    /// Fills `dest` with the next ⌈len/4⌉ words of keystream; whole
    /// kilobytes go straight from the kernel into `dest`.
    pub fn fill_bytes(&mut self, dest: &mut [u8]) {
        let start = 4 * self.word;
        let avail = BUF - start;
        if dest.len() <= avail {
            dest.copy_from_slice(&self.buf[start..start + dest.len()]);
            self.word += dest.len().div_ceil(4);
            return;
        }
        let (head, rest) = dest.split_at_mut(avail);
        head.copy_from_slice(&self.buf[start..]);
        let mut chunks = rest.chunks_exact_mut(BUF);
        for chunk in &mut chunks {
            let chunk: &mut [u8; BUF] = chunk.try_into().expect("chunks_exact yields BUF bytes");
            self.core.generate(chunk);
        }
        let tail = chunks.into_remainder();
        self.word = WORDS;
        if !tail.is_empty() {
            self.refill();
            tail.copy_from_slice(&self.buf[..tail.len()]);
            self.word = tail.len().div_ceil(4);
        }
    }

    /// The next keystream word.
    pub fn next_u32(&mut self) -> u32 {
        if self.word == WORDS {
            self.refill();
        }
        let i = 4 * self.word;
        self.word += 1;
        u32::from_le_bytes([
            self.buf[i],
            self.buf[i + 1],
            self.buf[i + 2],
            self.buf[i + 3],
        ])
    }

    /// The next two keystream words, the first as the low half.
    pub fn next_u64(&mut self) -> u64 {
        let lo = self.next_u32() as u64;
        lo | (self.next_u32() as u64) << 32
    }

    fn refill(&mut self) {
        self.core.generate(&mut self.buf);
        self.word = 0;
    }

    /// The stream positioned at block `block` (tests of the counter carry).
    #[cfg(test)]
    fn at_block(seed: [u8; 32], block: u64, kernel: Kernel) -> Self {
        let mut rng = Self::with_kernel(seed, kernel);
        rng.core.block = block;
        rng
    }
}

impl<const ROUNDS: usize> Core<ROUNDS> {
    /// The next sixteen blocks into `out`.
    fn generate(&mut self, out: &mut [u8; BUF]) {
        let (key, block) = (&self.key, self.block);
        match self.kernel {
            Kernel::Portable => portable_blocks::<ROUNDS>(key, block, out),
            // SAFETY: `Kernel::fastest` picks Avx2 only in a class the CPU
            // has (and tests only where AVX2 was detected).
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { avx2_blocks::<ROUNDS>(key, block, out) },
            // SAFETY: likewise for AVX-512 F, the one feature it enables.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { avx512::blocks::<ROUNDS>(key, block, out) },
        }
        self.block = block.wrapping_add(BLOCKS as u64);
    }
}

/// The generator state decides every later secret and error: wipe it.
impl<const ROUNDS: usize> Drop for ChaChaRng<ROUNDS> {
    fn drop(&mut self) {
        self.core.key.zeroize();
        self.buf.zeroize();
    }
}

/// Blocks per pass of the portable kernel: sixteen words of eight lanes fit
/// the 16 or 32 vector registers of 256-bit (or narrower) SIMD.
const PORTABLE_LANES: usize = 8;
type Lanes = [u32; PORTABLE_LANES];

/// The initial state of the blocks from `block` on, word-major: `s[j][i]`
/// is word j of block `block + i`.
fn initial_state(key: &[u32; 8], block: u64) -> [Lanes; 16] {
    let mut s = [[0u32; PORTABLE_LANES]; 16];
    for (j, &w) in SIGMA.iter().chain(key).enumerate() {
        s[j] = [w; PORTABLE_LANES];
    }
    let counters: [u64; PORTABLE_LANES] = std::array::from_fn(|i| block.wrapping_add(i as u64));
    s[12] = counters.map(|c| c as u32);
    s[13] = counters.map(|c| (c >> 32) as u32);
    s
}

/// One quarter round on words a, b, c, d of every block.
#[inline(always)]
fn quarter(x: &mut [Lanes; 16], a: usize, b: usize, c: usize, d: usize) {
    for (p, q, s, r) in [(a, b, d, 16), (c, d, b, 12), (a, b, d, 8), (c, d, b, 7)] {
        let sum: Lanes = std::array::from_fn(|i| x[p][i].wrapping_add(x[q][i]));
        x[s] = std::array::from_fn(|i| (x[s][i] ^ sum[i]).rotate_left(r));
        x[p] = sum;
    }
}

/// The reference kernel: sixteen blocks, eight at a time in word-major
/// order (the loops over blocks auto-vectorize to whatever SIMD the build,
/// or the enclosing `target_feature` function, allows).
#[inline(always)]
fn portable_blocks<const ROUNDS: usize>(key: &[u32; 8], block: u64, out: &mut [u8; BUF]) {
    for (pass, out) in out.chunks_exact_mut(64 * PORTABLE_LANES).enumerate() {
        let init = initial_state(key, block.wrapping_add((pass * PORTABLE_LANES) as u64));
        let mut x = init;
        for _ in 0..ROUNDS / 2 {
            quarter(&mut x, 0, 4, 8, 12);
            quarter(&mut x, 1, 5, 9, 13);
            quarter(&mut x, 2, 6, 10, 14);
            quarter(&mut x, 3, 7, 11, 15);
            quarter(&mut x, 0, 5, 10, 15);
            quarter(&mut x, 1, 6, 11, 12);
            quarter(&mut x, 2, 7, 8, 13);
            quarter(&mut x, 3, 4, 9, 14);
        }
        for (i, out_block) in out.chunks_exact_mut(64).enumerate() {
            for (j, o) in out_block.chunks_exact_mut(4).enumerate() {
                o.copy_from_slice(&x[j][i].wrapping_add(init[j][i]).to_le_bytes());
            }
        }
    }
}

/// [`portable_blocks`] compiled for AVX2, the tier below AVX-512 on x86-64
/// (a build for the x86-64 baseline would otherwise get 128-bit SSE2 only).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2_blocks<const ROUNDS: usize>(key: &[u32; 8], block: u64, out: &mut [u8; BUF]) {
    portable_blocks::<ROUNDS>(key, block, out);
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! Sixteen blocks at once: zmm j holds word j of the sixteen blocks, a
    //! 16×16 transpose at the end puts each block's words together.

    use super::{BLOCKS, BUF, SIGMA};
    use core::arch::x86_64::*;

    macro_rules! quarter {
        ($x:ident, $a:literal, $b:literal, $c:literal, $d:literal) => {
            $x[$a] = _mm512_add_epi32($x[$a], $x[$b]);
            $x[$d] = _mm512_rol_epi32::<16>(_mm512_xor_si512($x[$d], $x[$a]));
            $x[$c] = _mm512_add_epi32($x[$c], $x[$d]);
            $x[$b] = _mm512_rol_epi32::<12>(_mm512_xor_si512($x[$b], $x[$c]));
            $x[$a] = _mm512_add_epi32($x[$a], $x[$b]);
            $x[$d] = _mm512_rol_epi32::<8>(_mm512_xor_si512($x[$d], $x[$a]));
            $x[$c] = _mm512_add_epi32($x[$c], $x[$d]);
            $x[$b] = _mm512_rol_epi32::<7>(_mm512_xor_si512($x[$b], $x[$c]));
        };
    }

    /// Same output as [`super::portable_blocks`].
    #[target_feature(enable = "avx512f")]
    pub(super) fn blocks<const ROUNDS: usize>(key: &[u32; 8], block: u64, out: &mut [u8; BUF]) {
        let splat = |w: u32| _mm512_set1_epi32(w as i32);
        let lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        // 64-bit counters block + i: the low words wrap where they fall
        // below i, and those lanes carry into the high word.
        let lo = _mm512_add_epi32(splat(block as u32), lanes);
        let carry = _mm512_cmplt_epu32_mask(lo, lanes);
        let hi = splat((block >> 32) as u32);
        let hi = _mm512_mask_add_epi32(hi, carry, hi, splat(1));
        let zero = _mm512_setzero_si512();
        let init = [
            splat(SIGMA[0]),
            splat(SIGMA[1]),
            splat(SIGMA[2]),
            splat(SIGMA[3]),
            splat(key[0]),
            splat(key[1]),
            splat(key[2]),
            splat(key[3]),
            splat(key[4]),
            splat(key[5]),
            splat(key[6]),
            splat(key[7]),
            lo,
            hi,
            zero,
            zero,
        ];
        let mut x = init;
        for _ in 0..ROUNDS / 2 {
            quarter!(x, 0, 4, 8, 12);
            quarter!(x, 1, 5, 9, 13);
            quarter!(x, 2, 6, 10, 14);
            quarter!(x, 3, 7, 11, 15);
            quarter!(x, 0, 5, 10, 15);
            quarter!(x, 1, 6, 11, 12);
            quarter!(x, 2, 7, 8, 13);
            quarter!(x, 3, 4, 9, 14);
        }
        for (v, s) in x.iter_mut().zip(init) {
            *v = _mm512_add_epi32(*v, s);
        }
        // Interleave words within 128-bit lanes: u[r][g], lane l, holds
        // words 4g..4g+4 of block 4l + r.
        let mut u = [[zero; 4]; 4];
        for (g, &[a, b, c, d]) in x.as_chunks::<4>().0.iter().enumerate() {
            let (ab_lo, ab_hi) = (_mm512_unpacklo_epi32(a, b), _mm512_unpackhi_epi32(a, b));
            let (cd_lo, cd_hi) = (_mm512_unpacklo_epi32(c, d), _mm512_unpackhi_epi32(c, d));
            u[0][g] = _mm512_unpacklo_epi64(ab_lo, cd_lo);
            u[1][g] = _mm512_unpackhi_epi64(ab_lo, cd_lo);
            u[2][g] = _mm512_unpacklo_epi64(ab_hi, cd_hi);
            u[3][g] = _mm512_unpackhi_epi64(ab_hi, cd_hi);
        }
        // Then gather lane l of u[r][0..4]: block 4l + r.
        for (r, [u0, u1, u2, u3]) in u.into_iter().enumerate() {
            let even01 = _mm512_shuffle_i32x4::<0b10_00_10_00>(u0, u1);
            let odd01 = _mm512_shuffle_i32x4::<0b11_01_11_01>(u0, u1);
            let even23 = _mm512_shuffle_i32x4::<0b10_00_10_00>(u2, u3);
            let odd23 = _mm512_shuffle_i32x4::<0b11_01_11_01>(u2, u3);
            let rows = [
                (r, _mm512_shuffle_i32x4::<0b10_00_10_00>(even01, even23)),
                (r + 4, _mm512_shuffle_i32x4::<0b10_00_10_00>(odd01, odd23)),
                (r + 8, _mm512_shuffle_i32x4::<0b11_01_11_01>(even01, even23)),
                (r + 12, _mm512_shuffle_i32x4::<0b11_01_11_01>(odd01, odd23)),
            ];
            for (i, v) in rows {
                debug_assert!(i < BLOCKS);
                // SAFETY: i < 16, so bytes 64i..64i + 64 lie inside the
                // 1024-byte `out`; the store is unaligned.
                unsafe { _mm512_storeu_si512(out.as_mut_ptr().add(64 * i).cast(), v) };
            }
        }
    }
}

#[cfg(test)]
mod tests;
