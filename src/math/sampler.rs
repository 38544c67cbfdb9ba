//! Randomness for RLWE: uniform residues, uniform ternary secrets and
//! discrete Gaussian errors, all drawn from a ChaCha20 CSPRNG.

use super::modular::Modulus;
use super::poly::{Ntt, RnsPoly};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::{ChaCha12Rng, ChaCha20Rng};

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
    rng: ChaCha20Rng,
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
            rng: ChaCha20Rng::from_seed(seed),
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

    /// One standard normal variate (Box–Muller), for noise flooding.
    pub fn normal(&mut self) -> f64 {
        let u1 = ((self.rng.next_u64() >> 11) as f64 + 1.0) / 2f64.powi(53);
        let u2 = (self.rng.next_u64() >> 11) as f64 / 2f64.powi(53);
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn uniform_from_rng(rng: &mut impl Rng, m: &Modulus, out: &mut [u64]) {
    let p = m.value();
    // Words below the largest multiple of p under 2^64 are uniform modulo p;
    // the rest (fewer than p of 2^64: ≤ 2^-2 for p < 2^62, 2^-23 for a
    // 41-bit prime) are redrawn. Masking to p's bit length instead would
    // reject half the draws for primes just above a power of two.
    let limit = u64::MAX - (u64::MAX % p + 1) % p;
    let mut buf = [0u64; 512];
    let mut filled = 0;
    while filled < out.len() {
        rng.fill(&mut buf[..]);
        for &r in &buf {
            if r <= limit {
                out[filled] = m.reduce(r);
                filled += 1;
                if filled == out.len() {
                    break;
                }
            }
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
    let mut rng = ChaCha12Rng::from_seed(*seed);
    let mut p = RnsPoly::zero(n, moduli.len());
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
