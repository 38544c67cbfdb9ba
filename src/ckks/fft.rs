//! The special FFT of CKKS: evaluation of a degree-N/2 complex polynomial at
//! the primitive 2N-th roots ζ^(5^j), j < N/2 (the orbit of the rotation
//! group), in O(N log N) — the canonical embedding restricted to one
//! representative of each conjugate pair.

/// A complex number (re, im); the encoder needs only +, −, ×.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct C64 {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl C64 {
    #[inline]
    fn add(self, o: C64) -> C64 {
        C64 {
            re: self.re + o.re,
            im: self.im + o.im,
        }
    }
    #[inline]
    fn sub(self, o: C64) -> C64 {
        C64 {
            re: self.re - o.re,
            im: self.im - o.im,
        }
    }
    #[inline]
    fn mul(self, o: C64) -> C64 {
        C64 {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
}

/// Precomputed tables for N (slots n = N/2).
#[derive(Clone, Debug)]
pub(crate) struct SpecialFft {
    slots: usize,
    /// 2N.
    m: usize,
    /// 5^j mod 2N.
    rot_group: Vec<usize>,
    /// ζ^k = e^(2πik/2N), k = 0..=2N.
    ksi: Vec<C64>,
}

fn bit_reverse_in_place(v: &mut [C64]) {
    let n = v.len();
    let bits = n.trailing_zeros();
    for i in 0..n {
        let j = crate::math::ntt::bitrev(i, bits);
        if i < j {
            v.swap(i, j);
        }
    }
}

impl SpecialFft {
    pub fn new(n: usize) -> Self {
        let slots = n / 2;
        let m = 2 * n;
        let mut rot_group = Vec::with_capacity(slots);
        let mut g = 1usize;
        for _ in 0..slots {
            rot_group.push(g);
            g = (g * 5) % m;
        }
        let ksi = (0..=m)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / m as f64;
                C64 {
                    re: a.cos(),
                    im: a.sin(),
                }
            })
            .collect();
        SpecialFft {
            slots,
            m,
            rot_group,
            ksi,
        }
    }

    /// Coefficients w (n complex) → slots z_j = Σ_k w_k ζ^(k·5^j) (decoding).
    pub fn forward(&self, vals: &mut [C64]) {
        let size = vals.len().min(self.slots);
        let vals = &mut vals[..size];
        bit_reverse_in_place(vals);
        let mut len = 2;
        while len <= size {
            let (lenh, lenq) = (len / 2, len * 4);
            let shift = (self.m / lenq).trailing_zeros();
            for i in (0..size).step_by(len) {
                for j in 0..lenh {
                    // lenq and m are powers of two: mask and shift, no division.
                    let idx = (self.rot_group[j] & (lenq - 1)) << shift;
                    let u = vals[i + j];
                    let v = vals[i + j + lenh].mul(self.ksi[idx]);
                    vals[i + j] = u.add(v);
                    vals[i + j + lenh] = u.sub(v);
                }
            }
            len *= 2;
        }
    }

    /// Slots → coefficients (encoding); the exact inverse of `forward`.
    pub fn inverse(&self, vals: &mut [C64]) {
        let size = vals.len().min(self.slots);
        let vals = &mut vals[..size];
        let mut len = size;
        while len >= 2 {
            let (lenh, lenq) = (len / 2, len * 4);
            let shift = (self.m / lenq).trailing_zeros();
            for i in (0..size).step_by(len) {
                for j in 0..lenh {
                    let idx = (lenq - (self.rot_group[j] & (lenq - 1))) << shift;
                    let u = vals[i + j].add(vals[i + j + lenh]);
                    let v = vals[i + j].sub(vals[i + j + lenh]).mul(self.ksi[idx]);
                    vals[i + j] = u;
                    vals[i + j + lenh] = v;
                }
            }
            len /= 2;
        }
        bit_reverse_in_place(vals);
        let inv = 1.0 / size as f64;
        vals.iter_mut().for_each(|v| {
            v.re *= inv;
            v.im *= inv;
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_is_evaluation_at_the_rotation_orbit_and_inverse_inverts() {
        let n = 32;
        let fft = SpecialFft::new(n);
        let w: Vec<C64> = (0..n / 2)
            .map(|k| C64 {
                re: (k as f64).sin(),
                im: (k as f64 * 0.3).cos(),
            })
            .collect();
        let mut z = w.clone();
        fft.forward(&mut z);
        for (j, zj) in z.iter().enumerate() {
            let g = fft.rot_group[j];
            let mut acc = C64::default();
            for (k, wk) in w.iter().enumerate() {
                acc = acc.add(wk.mul(fft.ksi[(k * g) % (2 * n)]));
            }
            assert!((acc.re - zj.re).abs() < 1e-12 && (acc.im - zj.im).abs() < 1e-12);
        }
        fft.inverse(&mut z);
        for (a, b) in z.iter().zip(&w) {
            assert!((a.re - b.re).abs() < 1e-12 && (a.im - b.im).abs() < 1e-12);
        }
    }
}
