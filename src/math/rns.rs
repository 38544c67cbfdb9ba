//! Residue number system: a basis of coprime word-sized moduli, exact
//! centered reconstruction to f64 (Garner), and fast basis conversion.

use super::modular::{Modulus, ShoupConst};
use super::par;
use super::scratch::Scratch;
use super::simd;

/// Most limbs a basis may have (the wire format stores a level in a byte).
pub const MAX_LIMBS: usize = 64;

/// A basis q_0, …, q_{k−1} of distinct primes with the Garner constants for
/// every prefix q_0..q_i (so one table serves every CKKS level).
#[derive(Clone, Debug)]
pub struct RnsBasis {
    moduli: Vec<Modulus>,
    /// garner[i][j] = q_j^{-1} mod q_i for j < i.
    garner: Vec<Vec<ShoupConst>>,
}

impl RnsBasis {
    /// A basis from distinct primes; `None` if a modulus is invalid, two are
    /// equal, or there are more than [`MAX_LIMBS`].
    pub fn new(primes: &[u64]) -> Option<Self> {
        if primes.is_empty() || primes.len() > MAX_LIMBS {
            return None;
        }
        let moduli = primes
            .iter()
            .map(|&p| Modulus::new(p))
            .collect::<Option<Vec<_>>>()?;
        let mut garner = Vec::with_capacity(moduli.len());
        for (i, mi) in moduli.iter().enumerate() {
            let row = moduli[..i]
                .iter()
                .map(|mj| mi.inv(mj.value()).map(|v| mi.shoup(v)))
                .collect::<Option<Vec<_>>>()?;
            garner.push(row);
        }
        Some(RnsBasis { moduli, garner })
    }

    /// The moduli.
    pub fn moduli(&self) -> &[Modulus] {
        &self.moduli
    }

    /// Number of moduli.
    pub fn len(&self) -> usize {
        self.moduli.len()
    }

    /// Whether the basis is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.moduli.is_empty()
    }

    /// log2 of the product of the first `k` moduli.
    pub fn log2_prefix(&self, k: usize) -> f64 {
        self.moduli[..k.min(self.len())]
            .iter()
            .map(|m| (m.value() as f64).log2())
            .sum()
    }

    /// Every coefficient of a polynomial at once: `data` holds k limbs of n
    /// residues (limb-major, modulo q_0..q_{k−1}), `out[c]` receives the
    /// integer x_c in (−Q/2, Q/2] as the nearest f64 — the same values as
    /// [`RnsBasis::reconstruct_centered`], limb-major so every step is a
    /// vector pass. Garner's recursion runs on balanced digits (centered
    /// residues): their mixed-radix value is already the centered
    /// representative, and Horner's rule from the top digit loses at most a
    /// few ulps of |x|.
    pub fn reconstruct_centered_into(&self, data: &[u64], n: usize, out: &mut [f64]) {
        let k = (data.len() / n.max(1)).min(self.len());
        let mut digits = Scratch::take(k * n);
        digits.copy_from_slice(&data[..k * n]);
        let mut lifted = Scratch::take(n);
        for i in 1..k {
            let (lower, rest) = digits.split_at_mut(i * n);
            let t = &mut rest[..n];
            let mi = &self.moduli[i];
            for (j, (dj, mj)) in lower.chunks_exact(n).zip(&self.moduli).enumerate() {
                // t ← (t − d_j)·q_j^{-1} mod q_i, d_j the centered digit.
                simd::lift_centered(&mut lifted, dj, mj.value(), mi);
                simd::combine_mul_shoup_assign::<false>(t, &lifted, mi, self.garner[i][j]);
            }
        }
        let out = &mut out[..n];
        out.fill(0.0);
        for (d, m) in digits.chunks_exact(n).zip(&self.moduli[..k]).rev() {
            let q = m.value();
            let (qf, half) = (q as f64, q / 2);
            for (o, &u) in out.iter_mut().zip(d) {
                let centered = if u > half {
                    -((q - u) as f64)
                } else {
                    u as f64
                };
                *o = *o * qf + centered;
            }
        }
    }

    /// The integer x in (−Q/2, Q/2] with residues `x[i]` modulo q_0..q_{k−1}
    /// (k = x.len() ≤ len()), as the nearest f64 (one coefficient of
    /// [`RnsBasis::reconstruct_centered_into`]).
    pub fn reconstruct_centered(&self, x: &[u64]) -> f64 {
        let mut out = [0.0];
        self.reconstruct_centered_into(x, 1, &mut out);
        out[0]
    }
}

/// Converts residues modulo a basis Q = {q_i} into residues modulo another
/// basis B = {b_j} (the core of hybrid key switching, ModUp and ModDown).
///
/// The conversion is "exact centered": besides the fast-conversion sum
/// Σ [x_i·(Q/q_i)^{-1}]_{q_i}·(Q/q_i) it estimates the overflow
/// v = round(Σ y_i/q_i) in f64 and subtracts v·Q, so the output represents
/// the centered x ∈ (−Q/2, Q/2] (off by ±Q only when x is within f64 rounding
/// of ±Q/2).
#[derive(Clone, Debug)]
pub struct BasisConverter {
    from: Vec<Modulus>,
    to: Vec<Modulus>,
    /// (Q/q_i)^{-1} mod q_i.
    qhat_inv: Vec<ShoupConst>,
    /// 1/q_i.
    q_inv_f64: Vec<f64>,
    /// qhat_mod_b[j][i] = (Q/q_i) mod b_j.
    qhat_mod_b: Vec<Vec<ShoupConst>>,
    /// v_q_mod_b[j][v] = v·Q mod b_j for v = 0..=from.len() (zero beyond).
    v_q_mod_b: Vec<[u64; 16]>,
}

impl BasisConverter {
    /// A converter from `from` to `to`; `None` if the moduli of `from` are
    /// not pairwise coprime or more than 15.
    pub fn new(from: &[Modulus], to: &[Modulus]) -> Option<Self> {
        if from.is_empty() || from.len() > simd::MAX_DOT_TERMS {
            return None;
        }
        let prod_except = |m: &Modulus, skip: usize| {
            from.iter()
                .enumerate()
                .filter(|&(i, _)| i != skip)
                .fold(1 % m.value(), |acc, (_, q)| m.mul(acc, q.value()))
        };
        let qhat_inv = from
            .iter()
            .enumerate()
            .map(|(i, m)| m.inv(prod_except(m, i)).map(|v| m.shoup(v)))
            .collect::<Option<Vec<_>>>()?;
        let qhat_mod_b = to
            .iter()
            .map(|b| {
                (0..from.len())
                    .map(|i| b.shoup(prod_except(b, i)))
                    .collect()
            })
            .collect();
        let v_q_mod_b = to
            .iter()
            .map(|b| {
                let q = prod_except(b, usize::MAX);
                let mut row = [0u64; 16];
                for (v, r) in row.iter_mut().enumerate().take(from.len() + 1) {
                    *r = b.mul(v as u64, q);
                }
                row
            })
            .collect();
        Some(BasisConverter {
            from: from.to_vec(),
            to: to.to_vec(),
            qhat_inv,
            q_inv_f64: from.iter().map(|m| 1.0 / m.value() as f64).collect(),
            qhat_mod_b,
            v_q_mod_b,
        })
    }

    /// Source basis size.
    pub fn from_len(&self) -> usize {
        self.from.len()
    }

    /// Target basis size.
    pub fn to_len(&self) -> usize {
        self.to.len()
    }

    /// `input`: from_len() limbs of n coefficients (limb-major, coefficient
    /// form); `output`: to_len() limbs of n coefficients. n = input.len() /
    /// from_len(); a short `output` receives only its complete limbs.
    pub fn convert(&self, input: &[u64], output: &mut [u64]) {
        let k = self.from.len();
        let n = input.len() / k;
        if n == 0 {
            return;
        }
        if k == 1 {
            self.convert_one(&input[..n], output);
            return;
        }
        // Pass 1: y_i = [x_i · (Q/q_i)^{-1}]_{q_i} and the overflow count
        // v = round(Σ y_i / q_i) ∈ 0..=k.
        let (mut y, mut v) = (Scratch::take(k * n), Scratch::take(n));
        let x = &input[..k * n];
        simd::scale_and_count(
            x,
            n,
            &self.from,
            &self.qhat_inv,
            &self.q_inv_f64,
            &mut y,
            &mut v,
        );
        // Pass 2, per target limb: Σ y_i·(Q/q_i) − v·Q, reduced term by term.
        let (y, v) = (&y[..], &v[..]);
        let limbs = self.to.len().min(output.len() / n);
        par::for_each_limb(&mut output[..limbs * n], n, |i, out| {
            let (row, vq) = (&self.qhat_mod_b[i], &self.v_q_mod_b[i]);
            simd::dot_sub(out, y, n, row, vq, v, &self.to[i], &self.from);
        });
    }

    /// One source prime q: the centered value is x − q·[x > q/2]; branch-free.
    fn convert_one(&self, input: &[u64], output: &mut [u64]) {
        let n = input.len();
        let q = self.from[0].value();
        for (out, b) in output.chunks_exact_mut(n).zip(&self.to) {
            simd::lift_centered(out, input, q, b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::primes::ntt_primes;
    use proptest::prelude::*;

    fn basis() -> (Vec<u64>, Vec<u64>) {
        let q = ntt_primes(40, 16, 3, &[]).unwrap();
        let p = ntt_primes(50, 16, 2, &q).unwrap();
        (q, p)
    }

    proptest! {
        #[test]
        fn reconstruction_is_centered_and_exact(v in -(1i64 << 62)..(1i64 << 62), lo in any::<u32>()) {
            let (q, _) = basis();
            let b = RnsBasis::new(&q).unwrap();
            // x = v·2^32 + lo, well inside (−Q/2, Q/2] with Q ≈ 2^120.
            let x = (v as i128) * (1i128 << 32) + lo as i128;
            let res: Vec<u64> = q.iter().map(|&p| x.rem_euclid(p as i128) as u64).collect();
            let got = b.reconstruct_centered(&res);
            prop_assert!((got - x as f64).abs() <= (x as f64).abs() * 1e-15 + 0.5);
        }

        #[test]
        fn polynomial_reconstruction_is_centered_and_exact(
            xs in proptest::collection::vec(any::<i128>(), 1..40),
        ) {
            // A 50-, 40-, 30-bit basis (Q ≈ 2^120: every x fits an i128),
            // wider primes first as in CKKS chains, so digits are lifted down.
            let q: Vec<u64> = [50, 40, 30]
                .iter()
                .map(|&bits| ntt_primes(bits, 16, 1, &[]).unwrap()[0])
                .collect();
            let b = RnsBasis::new(&q).unwrap();
            let big_q: i128 = q.iter().map(|&p| p as i128).product();
            let half = (big_q - 1) / 2;
            // x folded into [−(Q−1)/2, (Q−1)/2], the edges included.
            let mut xs: Vec<i128> = xs.iter().map(|x| x.rem_euclid(big_q) - half).collect();
            xs.extend([half, -half, 0, 1, -1]);
            let n = xs.len();
            let data: Vec<u64> = q
                .iter()
                .flat_map(|&p| xs.iter().map(move |x| x.rem_euclid(p as i128) as u64))
                .collect();
            let mut got = vec![0.0; n];
            b.reconstruct_centered_into(&data, n, &mut got);
            for (g, x) in got.iter().zip(&xs) {
                let x = *x as f64;
                prop_assert!((g - x).abs() <= x.abs() * 1e-15, "{} vs {}", g, x);
            }
        }

        #[test]
        fn conversion_is_exact_for_centered_values(x in -(1i128 << 110)..(1i128 << 110)) {
            let (q, p) = basis();
            let from: Vec<Modulus> = q.iter().map(|&v| Modulus::new(v).unwrap()).collect();
            let to: Vec<Modulus> = p.iter().map(|&v| Modulus::new(v).unwrap()).collect();
            let conv = BasisConverter::new(&from, &to).unwrap();
            let input: Vec<u64> = q.iter().map(|&m| x.rem_euclid(m as i128) as u64).collect();
            let mut out = vec![0u64; p.len()];
            conv.convert(&input, &mut out);
            let expect: Vec<u64> = p.iter().map(|&m| x.rem_euclid(m as i128) as u64).collect();
            prop_assert_eq!(out, expect);
        }
    }

    proptest! {
        #[test]
        fn single_prime_conversion_is_centered(x in -(1i128 << 38)..(1i128 << 38)) {
            let (q, p) = basis();
            let from = [Modulus::new(q[0]).unwrap()];
            let to: Vec<Modulus> = p.iter().chain(&q[1..]).map(|&v| Modulus::new(v).unwrap()).collect();
            let conv = BasisConverter::new(&from, &to).unwrap();
            let mut out = vec![0u64; to.len()];
            conv.convert(&[x.rem_euclid(q[0] as i128) as u64], &mut out);
            let expect: Vec<u64> = to.iter().map(|m| x.rem_euclid(m.value() as i128) as u64).collect();
            prop_assert_eq!(out, expect);
        }
    }

    #[test]
    fn rejects_duplicates() {
        let (q, _) = basis();
        assert!(RnsBasis::new(&[q[0], q[0]]).is_none());
    }
}
