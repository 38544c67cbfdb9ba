//! Randomness for RLWE: uniform residues, uniform ternary secrets and
//! discrete Gaussian errors, all drawn from a ChaCha20 CSPRNG.

use super::chacha::{ChaCha12, ChaCha20, ChaChaRng};
use super::modular::Modulus;
use super::poly::{Ntt, RnsPoly};
use super::simd;

/// Standard deviation of the error distribution (HomomorphicEncryption.org).
pub const SIGMA: f64 = 3.2;
/// Errors are truncated at ⌊6σ⌋.
pub const GAUSSIAN_BOUND: i64 = 19;

/// Failure to obtain OS entropy.
#[derive(Debug, thiserror::Error)]
#[error("the operating system random source failed: {0}")]
pub struct EntropyError(String);

/// A ChaCha20 CSPRNG with the CKKS sampling distributions.
pub struct Sampler {
    rng: ChaCha20,
    /// cdt[k] = 2^63 · P(|e| ≤ k).
    cdt: [u64; GAUSSIAN_BOUND as usize + 1],
}

fn gaussian_cdt() -> [u64; GAUSSIAN_BOUND as usize + 1] {
    let w =
        |k: i64| (-(k * k) as f64 / (2.0 * SIGMA * SIGMA)).exp() * if k == 0 { 1.0 } else { 2.0 };
    let total: f64 = (0..=GAUSSIAN_BOUND).map(w).sum();
    let mut cdt = [0u64; GAUSSIAN_BOUND as usize + 1];
    let mut acc = 0.0;
    for k in 0..=GAUSSIAN_BOUND {
        acc += w(k) / total;
        cdt[k as usize] = (acc * 2f64.powi(63)).min(u64::MAX as f64) as u64;
    }
    cdt[GAUSSIAN_BOUND as usize] = u64::MAX; // close the table exactly
    cdt
}

impl Sampler {
    /// A sampler seeded from the operating system's entropy source.
    pub fn from_os_entropy() -> Result<Self, EntropyError> {
        let mut seed = [0u8; 32];
        getrandom::fill(&mut seed).map_err(|e| EntropyError(e.to_string()))?;
        Ok(Self::from_seed(seed))
    }

    /// A deterministic sampler from a fixed seed: FOR TESTS AND REPRODUCIBLE
    /// RUNS ONLY — anyone knowing the seed knows every key and noise.
    pub fn from_seed_insecure(seed: [u8; 32]) -> Self {
        Self::from_seed(seed)
    }

    fn from_seed(seed: [u8; 32]) -> Self {
        Sampler {
            rng: ChaCha20::from_seed(seed),
            cdt: gaussian_cdt(),
        }
    }

    /// 32 fresh random bytes (e.g. a seed for the uniform part of a
    /// symmetric ciphertext).
    pub fn seed(&mut self) -> [u8; 32] {
        let mut s = [0u8; 32];
        self.rng.fill_bytes(&mut s);
        s
    }

    /// Fills `out` with uniform residues modulo m.
    pub fn uniform_into(&mut self, m: &Modulus, out: &mut [u64]) {
        uniform_from_rng(&mut self.rng, m, out);
    }

    /// n coefficients uniform in {−1, 0, 1}.
    pub fn ternary(&mut self, n: usize) -> Vec<i64> {
        let mut out = Vec::with_capacity(n);
        let mut buf = [0u8; 64];
        while out.len() < n {
            self.rng.fill_bytes(&mut buf);
            // 255 = 3·85: rejecting 255 leaves bytes uniform modulo 3.
            out.extend(
                buf.iter()
                    .filter(|&&b| b < 255)
                    .map(|&b| (b % 3) as i64 - 1)
                    .take(n - out.len()),
            );
        }
        out
    }

    /// n coefficients from the discrete Gaussian of width σ = 3.2 truncated
    /// at ±19 (cumulative table with 63-bit resolution).
    pub fn gaussian(&mut self, n: usize) -> Vec<i64> {
        let cdt = self.cdt;
        let mut out = Vec::with_capacity(n);
        let mut buf = [0u8; 2048];
        while out.len() < n {
            self.rng.fill_bytes(&mut buf);
            let take = (n - out.len()).min(buf.len() / 8);
            out.extend(buf.chunks_exact(8).take(take).map(|b| {
                let mut w = [0u8; 8];
                w.copy_from_slice(b);
                let r = u64::from_le_bytes(w);
                let u = r >> 1;
                // Branch-free inverse CDT: k = #{entries ≤ u} (the last entry
                // is 2^64 − 1 > u, so k ≤ GAUSSIAN_BOUND).
                let mut k = 0i64;
                for &c in &cdt {
                    k += (u >= c) as i64;
                }
                if r & 1 == 1 { -k } else { k }
            }));
        }
        out
    }

    /// n independent standard normal variates, for noise flooding:
    /// Marsaglia's polar method, both variates of each accepted pair
    /// (u, v) uniform in the unit disc, (u, v)·√(−2 ln s / s) with
    /// s = u² + v² — one logarithm and square root per two, no sine or
    /// cosine (a pair is accepted with probability π/4).
    pub fn normals(&mut self, n: usize) -> Vec<f64> {
        // Uniform on (−1, 1) in steps of 2^-52: 53 random bits, centered.
        let unit = |w: u64| ((w >> 11) as f64 + 0.5) / 2f64.powi(52) - 1.0;
        let mut out = Vec::with_capacity(n + 1);
        while out.len() < n {
            let (u, v) = (unit(self.rng.next_u64()), unit(self.rng.next_u64()));
            let s = u * u + v * v;
            if s >= 1.0 || s == 0.0 {
                continue;
            }
            let f = (-2.0 * s.ln() / s).sqrt();
            out.extend([u * f, v * f]);
        }
        out.truncate(n);
        out
    }
}

/// Lemire's exact interval map for residues below p from L-bit words:
/// x·p = hi·2^L + lo, and hi is uniform below p over the words with
/// lo ≥ 2^L mod p (each hi value then has exactly ⌊2^L/p⌋ preimages).
#[derive(Clone, Copy)]
struct Lemire {
    p: u64,
    /// L, the candidate width in bits (a multiple of 8, at most 64).
    bits: u32,
    /// 2^L mod p.
    threshold: u64,
}

impl Lemire {
    /// Candidates of whole bytes, at least 6 bits wider than p (so at most
    /// one in 64 is rejected, except when p needs all 64 bits).
    fn new(p: u64) -> Self {
        let p_bits = 64 - p.leading_zeros();
        let bits = (8 * (p_bits + 6).div_ceil(8)).min(64);
        let threshold = ((1u128 << bits) % p as u128) as u64;
        Lemire { p, bits, threshold }
    }

    fn bytes(&self) -> usize {
        self.bits as usize / 8
    }

    /// The residue for the candidate word x < 2^L, and whether it is kept.
    #[inline]
    fn map(&self, x: u64) -> (u64, bool) {
        let m = x as u128 * self.p as u128;
        let lo = (m as u64) & (u64::MAX >> (64 - self.bits));
        ((m >> self.bits) as u64, lo >= self.threshold)
    }
}

/// Uniform residues modulo m by Lemire's exact rejection method, candidates
/// read from ChaCha output drawn in bulk (a buffer at a time) and accepted
/// without a branch.
fn uniform_from_rng<const R: usize>(rng: &mut ChaChaRng<R>, m: &Modulus, out: &mut [u64]) {
    const BUF: usize = 4096;
    let lemire = Lemire::new(m.value());
    let bytes = lemire.bytes();
    let mask = u64::MAX >> (64 - lemire.bits);
    // 16 spare bytes so every candidate is read as one 8-byte word (the mask
    // drops the bytes beyond its own), and the vector kernel's 64-byte loads
    // stay inside.
    let mut buf = [0u8; BUF + 16];
    let mut k = 0;
    while k < out.len() {
        // Candidates for the rest with some slack for rejections (rare: at
        // most one in 4), at most a buffer.
        let rest = out.len() - k;
        let count = (rest + rest / 4 + 8).min(BUF / bytes);
        rng.fill_bytes(&mut buf[..count * bytes]);
        let mut first = 0;
        if bytes == 6 {
            let (used, made) =
                simd::lemire48(&buf, count, lemire.p, lemire.threshold, &mut out[k..]);
            (first, k) = (used, k + made);
        }
        for c in first..count {
            if k == out.len() {
                return;
            }
            let word: [u8; 8] = buf[c * bytes..c * bytes + 8]
                .try_into()
                .expect("8 bytes: c·bytes + 8 ≤ BUF + 16");
            let (r, keep) = lemire.map(u64::from_le_bytes(word) & mask);
            out[k] = r;
            k += keep as usize;
        }
    }
}

/// The uniform polynomial (taken to be in NTT form, where uniform is
/// uniform) expanded deterministically from a 32-byte seed over `moduli`.
/// Sender and receiver expand the same seed to the same polynomial.
///
/// The expansion is ChaCha12 (rand's `StdRng` choice; the best published
/// attacks reach 7 rounds): it only has to make the public part `a` of a
/// ciphertext look uniform, and it is the bulk of the randomness — N words
/// per limb, drawn by the plant and again by the cloud — where ChaCha20
/// cost 10% of an encrypted closed-loop sample. Secrets and errors keep
/// ChaCha20 ([`Sampler`]).
pub fn uniform_from_seed(seed: &[u8; 32], moduli: &[Modulus], n: usize) -> RnsPoly<Ntt> {
    let mut rng = ChaCha12::from_seed(*seed);
    let mut p = RnsPoly::for_overwrite(n, moduli.len());
    for (i, m) in moduli.iter().enumerate() {
        uniform_from_rng(&mut rng, m, p.limb_mut(i));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distributions_have_the_right_moments() {
        let mut s = Sampler::from_seed_insecure([7; 32]);
        let n = 200_000;
        let g = s.gaussian(n);
        let mean = g.iter().sum::<i64>() as f64 / n as f64;
        let var = g.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.05, "{mean}");
        assert!((var.sqrt() - SIGMA).abs() < 0.05, "{}", var.sqrt());
        assert!(g.iter().all(|x| x.abs() <= GAUSSIAN_BOUND));
        let t = s.ternary(n);
        for v in -1..=1 {
            let frac = t.iter().filter(|&&x| x == v).count() as f64 / n as f64;
            assert!((frac - 1.0 / 3.0).abs() < 0.01);
        }
        let m = Modulus::new(97).unwrap();
        let mut u = vec![0; 10_000];
        s.uniform_into(&m, &mut u);
        assert!(u.iter().all(|&x| x < 97));
        assert!((u.iter().sum::<u64>() as f64 / 10_000.0 - 48.0).abs() < 2.0);
    }

    /// Both variates of a pair are standard normal and uncorrelated: mean
    /// 0, variance 1, kurtosis 3 (each within 5 standard errors at
    /// n = 200 000: 0.011, 0.016, 0.055), and the product of the two
    /// variates of a pair has mean 0 (standard error 0.0032 over its
    /// 100 000 pairs).
    #[test]
    fn normals_are_standard_and_pairs_independent() {
        let mut s = Sampler::from_seed_insecure([5; 32]);
        let n = 200_000;
        let x = s.normals(n);
        assert_eq!(x.len(), n);
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let kurt = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64 / var.powi(2);
        assert!(mean.abs() < 0.011, "{mean}");
        assert!((var - 1.0).abs() < 0.016, "{var}");
        assert!((kurt - 3.0).abs() < 0.055, "{kurt}");
        let cross = x.chunks_exact(2).map(|p| p[0] * p[1]).sum::<f64>() / (n / 2) as f64;
        assert!(cross.abs() < 0.016, "{cross}");
        assert_eq!(s.normals(3).len(), 3);
    }

    #[test]
    fn vector_lemire_keeps_what_the_scalar_map_keeps() {
        // Primes of 35 to 42 bits take 48-bit candidates; thresholds from
        // the real map, and a large one so that many candidates are rejected.
        let mut s = Sampler::from_seed_insecure([9; 32]);
        for p in [(1u64 << 34) + 25, 1099511922689, (1 << 42) - 11] {
            let mut l = Lemire::new(p);
            assert_eq!(l.bytes(), 6);
            for threshold in [l.threshold, 1 << 47] {
                l.threshold = threshold;
                let mut bytes = vec![0u8; 6 * 1000 + 16];
                s.rng.fill_bytes(&mut bytes);
                let mut out = vec![0u64; 900];
                let (used, made) = simd::lemire48(&bytes, 1000, l.p, l.threshold, &mut out);
                let expected: Vec<u64> = (0..used)
                    .filter_map(|c| {
                        let w = u64::from_le_bytes(bytes[6 * c..6 * c + 8].try_into().unwrap());
                        let (r, keep) = l.map(w & ((1 << 48) - 1));
                        keep.then_some(r)
                    })
                    .collect();
                assert_eq!(&out[..made], &expected[..]);
                #[cfg(target_arch = "x86_64")]
                if simd::ifma_available() {
                    assert!(used > 0);
                }
            }
        }
    }

    #[test]
    fn lemire_map_is_exactly_uniform() {
        // Every 8- or 16-bit candidate word, counted: each residue must be
        // kept equally often.
        for (p, bits) in [
            (2u64, 8),
            (3, 8),
            (5, 8),
            (97, 8),
            (255, 16),
            (257, 16),
            (1000, 16),
        ] {
            let l = Lemire {
                p,
                bits,
                threshold: ((1u64 << bits) % p),
            };
            let mut hits = vec![0u32; p as usize];
            for x in 0..1u64 << bits {
                let (r, keep) = l.map(x);
                assert!(r < p);
                if keep {
                    hits[r as usize] += 1;
                }
            }
            assert!(
                hits.iter().all(|&h| h == ((1u64 << bits) / p) as u32),
                "p={p}"
            );
        }
        assert_eq!(Lemire::new(97).bits, 16);
        assert_eq!(Lemire::new((1 << 40) + 1).bits, 48);
        assert_eq!(Lemire::new((1 << 61) - 1).bits, 64);
    }

    #[test]
    fn uniform_residues_cover_the_range_evenly() {
        // Moduli just above and below powers of two (worst and best
        // rejection rates), one byte to eight bytes per candidate.
        for p in [
            2u64,
            3,
            257,
            (1 << 40) + 15,
            (1 << 41) - 21,
            (1 << 61) - 1,
            (1 << 62) - 57,
        ] {
            let m = Modulus::new(p).unwrap();
            let mut s = Sampler::from_seed_insecure([3; 32]);
            let n = 40_000;
            let mut u = vec![0; n];
            s.uniform_into(&m, &mut u);
            assert!(u.iter().all(|&x| x < p));
            // Mean and the fraction in the top half of [0, p), within ~6σ.
            let mean = u.iter().map(|&x| x as f64 / p as f64).sum::<f64>() / n as f64;
            let expect = (p - 1) as f64 / 2.0 / p as f64;
            assert!((mean - expect).abs() < 0.01, "p={p} mean={mean}");
            let top = u.iter().filter(|&&x| x >= p / 2 + p % 2).count() as f64 / n as f64;
            assert!(
                (top - (p / 2) as f64 / p as f64).abs() < 0.015,
                "p={p} top={top}"
            );
        }
    }

    #[test]
    fn seed_expansion_is_deterministic() {
        let m = [Modulus::new(97).unwrap(), Modulus::new(193).unwrap()];
        assert_eq!(
            uniform_from_seed(&[1; 32], &m, 16),
            uniform_from_seed(&[1; 32], &m, 16)
        );
        assert_ne!(
            uniform_from_seed(&[1; 32], &m, 16),
            uniform_from_seed(&[2; 32], &m, 16)
        );
    }
}
