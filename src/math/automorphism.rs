//! Galois automorphisms X → X^g (g odd) on polynomials in NTT form: a fixed
//! permutation of the evaluations, the same for every prime, since every
//! limb uses the order `fwd[j] = a(ψ^(2·bitrev(j)+1))`.
//!
//! In that order the permutation moves whole aligned blocks of eight: the
//! low three bits of j are the top three of the natural index i, and
//! i ↦ g·i + (g−1)/2 (mod n) changes the top three bits of i only by a
//! carry-free sum, never the low ones. So each block is one 64-byte load, one
//! lane permute and one store instead of eight scattered reads; the kernels
//! walk the source in order and scatter whole blocks (stores do not wait
//! for a cache miss the way loads do).

use super::ntt::bitrev;
use super::poly::{Ntt, RnsPoly};
use super::simd;

/// Lanes per block.
const BLOCK: usize = 8;

/// X → X^g as an NTT-domain permutation: `out[j] = in[perm[j]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Automorphism {
    element: usize,
    n: usize,
    /// The permutation itself, kept only where there is no block form.
    perm: Vec<u32>,
    /// Per source block, in order: (first index of its output block, source
    /// lane of each output lane as one byte), so that
    /// out[dst + l] = in[8·s + lanes[l]]. Empty when n < 8 (the scalar path
    /// then runs; the block structure is checked, not assumed).
    blocks: Vec<(u32, [u8; BLOCK])>,
}

impl Automorphism {
    /// X → X^g for polynomials of size n (a power of two); g odd, below 2n.
    pub fn new(n: usize, g: usize) -> Self {
        assert!(
            n.is_power_of_two() && g % 2 == 1 && g < 2 * n,
            "g odd in 1..2n"
        );
        let bits = n.trailing_zeros();
        let perm: Vec<u32> = (0..n)
            .map(|j| {
                let e = (g * (2 * bitrev(j, bits) + 1)) % (2 * n);
                bitrev((e - 1) / 2, bits) as u32
            })
            .collect();
        let block_of = |x: u32| x & !(BLOCK as u32 - 1);
        let structured = n >= BLOCK
            && perm
                .chunks_exact(BLOCK)
                .all(|b| b.iter().all(|&x| block_of(x) == block_of(b[0])));
        let blocks = if structured {
            let mut by_source = vec![(0, [0; BLOCK]); n / BLOCK];
            for (dst, b) in perm.chunks_exact(BLOCK).enumerate() {
                let start = block_of(b[0]);
                by_source[start as usize / BLOCK] = (
                    (dst * BLOCK) as u32,
                    std::array::from_fn(|l| (b[l] - start) as u8),
                );
            }
            by_source
        } else {
            Vec::new()
        };
        Automorphism {
            element: g,
            n,
            perm: if blocks.is_empty() { perm } else { Vec::new() },
            blocks,
        }
    }

    /// The Galois element g.
    pub fn element(&self) -> usize {
        self.element
    }

    /// The polynomial size it acts on.
    pub fn n(&self) -> usize {
        self.n
    }

    /// σ⁻¹: X → X^(g⁻¹ mod 2n).
    pub fn inverse(&self) -> Automorphism {
        let two_n = 2 * self.n() as u64;
        // The odd residues modulo 2n form a group of order n, so g^(n−1) = g⁻¹.
        let (mut inv, mut base, mut e) = (1u64, self.element as u64, self.n() as u64 - 1);
        while e > 0 {
            if e & 1 == 1 {
                inv = inv * base % two_n;
            }
            base = base * base % two_n;
            e >>= 1;
        }
        Automorphism::new(self.n(), inv as usize)
    }

    /// The block form for the vector kernels (empty: use [`Self::apply`]).
    pub(crate) fn blocks(&self) -> &[(u32, [u8; BLOCK])] {
        &self.blocks
    }

    /// σ(poly), limb by limb.
    pub fn apply(&self, poly: &RnsPoly<Ntt>) -> RnsPoly<Ntt> {
        let n = self.n();
        assert_eq!(poly.n(), n, "automorphism and polynomial sizes");
        let mut out = RnsPoly::for_overwrite(n, poly.limb_count());
        for (dst, src) in out.data.chunks_exact_mut(n).zip(poly.data.chunks_exact(n)) {
            if self.blocks.is_empty() {
                dst.iter_mut()
                    .zip(&self.perm)
                    .for_each(|(d, &p)| *d = src[p as usize]);
            } else {
                simd::permute_blocks(dst, src, &self.blocks);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ntt::NttPlan;
    use crate::math::primes::ntt_primes;

    /// σ in the NTT domain equals X → X^g on coefficients (with the sign of
    /// X^n = −1), for the block path (n ≥ 8) and the scalar one.
    #[test]
    fn matches_the_coefficient_map() {
        for log_n in [2, 3, 4, 10] {
            let n = 1usize << log_n;
            let p = ntt_primes(30, n, 1, &[]).unwrap()[0];
            let plan = NttPlan::new(n, p).unwrap();
            let m = plan.modulus();
            let a: Vec<u64> = (0..n as u64).map(|i| (i * 7919 + 13) % p).collect();
            for g in [3, 5, 2 * n - 1, (5 * 5 * 5) % (2 * n)] {
                let g = if g % 2 == 0 { g + 1 } else { g };
                let mut mapped = vec![0; n];
                for (i, &c) in a.iter().enumerate() {
                    let e = (i * g) % (2 * n);
                    if e < n {
                        mapped[e] = m.add(mapped[e], c);
                    } else {
                        mapped[e - n] = m.sub(mapped[e - n], c);
                    }
                }
                plan.fwd(&mut mapped);
                let mut fa = a.clone();
                plan.fwd(&mut fa);
                let auto = Automorphism::new(n, g);
                assert_eq!(auto.blocks.is_empty(), n < BLOCK);
                let poly = RnsPoly::<Ntt>::from_raw(n, fa).unwrap();
                assert_eq!(auto.apply(&poly).limb(0), &mapped[..], "n={n} g={g}");
                assert_eq!(auto.inverse().apply(&auto.apply(&poly)), poly);
            }
        }
    }
}
