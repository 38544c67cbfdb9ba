//! Arithmetic modulo a word-sized prime, with precomputed constants so hot
//! loops never divide: Barrett reduction of 128-bit products and Shoup
//! multiplication by a fixed constant.

/// A modulus `p < 2^62` with its Barrett constant `floor(2^128 / p)`.
///
/// All RNS limbs use it; the 62-bit cap leaves headroom for lazy additions
/// (`a + b < 2^63`) and for the Shoup trick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Modulus {
    p: u64,
    /// floor(2^128 / p) as (low, high) words.
    ratio: (u64, u64),
    /// floor(2^64 / p), for single-word Barrett reduction.
    ratio64: u64,
}

/// A constant `w` prepared for fast multiplication modulo `p`
/// (`w_shoup = floor(w · 2^64 / p)`), for loops multiplying many values by
/// the same `w`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShoupConst {
    /// The constant, reduced modulo p.
    pub w: u64,
    /// floor(w · 2^64 / p).
    pub w_shoup: u64,
}

/// Largest supported modulus bit size (exclusive bound 2^62).
pub const MAX_MODULUS_BITS: u32 = 62;

impl Modulus {
    /// The modulus `p`; `None` unless `2 ≤ p < 2^62`.
    pub fn new(p: u64) -> Option<Self> {
        if !(2..(1u64 << MAX_MODULUS_BITS)).contains(&p) {
            return None;
        }
        let r = u128::MAX / p as u128;
        // floor((2^128 - 1)/p) equals floor(2^128/p) unless p divides 2^128,
        // i.e. p is a power of two; then add the missing one.
        let r = if (r + 1).wrapping_mul(p as u128) == 0 {
            r + 1
        } else {
            r
        };
        Some(Modulus {
            p,
            ratio: (r as u64, (r >> 64) as u64),
            ratio64: ((1u128 << 64) / p as u128) as u64,
        })
    }

    /// The value of the modulus.
    #[inline]
    pub fn value(&self) -> u64 {
        self.p
    }

    /// Bit length of p.
    pub fn bits(&self) -> u32 {
        64 - self.p.leading_zeros()
    }

    /// (a + b) mod p for a, b < p.
    #[inline]
    pub fn add(&self, a: u64, b: u64) -> u64 {
        let s = a + b;
        if s >= self.p { s - self.p } else { s }
    }

    /// (a − b) mod p for a, b < p.
    #[inline]
    pub fn sub(&self, a: u64, b: u64) -> u64 {
        if a >= b { a - b } else { a + self.p - b }
    }

    /// (−a) mod p for a < p.
    #[inline]
    pub fn neg(&self, a: u64) -> u64 {
        if a == 0 { 0 } else { self.p - a }
    }

    /// x mod p for any 128-bit x (Barrett, one correction step).
    #[inline]
    pub fn reduce_u128(&self, x: u128) -> u64 {
        let (x0, x1) = (x as u64, (x >> 64) as u64);
        let (r0, r1) = self.ratio;
        let carry = ((x0 as u128 * r0 as u128) >> 64) as u64;
        let t = x0 as u128 * r1 as u128 + carry as u128;
        let (t1, t3) = (t as u64, (t >> 64) as u64);
        let u = x1 as u128 * r0 as u128 + t1 as u128;
        let q = x1
            .wrapping_mul(r1)
            .wrapping_add(t3)
            .wrapping_add((u >> 64) as u64);
        let r = x0.wrapping_sub(q.wrapping_mul(self.p));
        if r >= self.p { r - self.p } else { r }
    }

    /// x mod p for any u64 (single-word Barrett: the quotient estimate is
    /// off by at most one, fixed by one conditional subtraction).
    #[inline]
    pub fn reduce(&self, x: u64) -> u64 {
        let q = ((x as u128 * self.ratio64 as u128) >> 64) as u64;
        let r = x.wrapping_sub(q.wrapping_mul(self.p));
        if r >= self.p { r - self.p } else { r }
    }

    /// (a · b) mod p for a, b < 2^64.
    #[inline]
    pub fn mul(&self, a: u64, b: u64) -> u64 {
        self.reduce_u128(a as u128 * b as u128)
    }

    /// Prepares `w` for [`Modulus::mul_shoup`].
    pub fn shoup(&self, w: u64) -> ShoupConst {
        let w = self.reduce(w);
        ShoupConst {
            w,
            w_shoup: (((w as u128) << 64) / self.p as u128) as u64,
        }
    }

    /// (x · w) mod p for any x < 2^64, using the precomputed quotient (the
    /// quotient estimate is off by at most one).
    #[inline]
    pub fn mul_shoup(&self, x: u64, w: ShoupConst) -> u64 {
        let q = ((x as u128 * w.w_shoup as u128) >> 64) as u64;
        let r = x.wrapping_mul(w.w).wrapping_sub(q.wrapping_mul(self.p));
        if r >= self.p { r - self.p } else { r }
    }

    /// a^e mod p.
    pub fn pow(&self, mut a: u64, mut e: u64) -> u64 {
        let mut r = 1 % self.p;
        a = self.reduce(a);
        while e > 0 {
            if e & 1 == 1 {
                r = self.mul(r, a);
            }
            a = self.mul(a, a);
            e >>= 1;
        }
        r
    }

    /// The inverse of a modulo p, if gcd(a, p) = 1 (extended Euclid, works
    /// for composite p too).
    pub fn inv(&self, a: u64) -> Option<u64> {
        let (mut r0, mut r1) = (self.p as i128, self.reduce(a) as i128);
        let (mut t0, mut t1) = (0i128, 1i128);
        while r1 != 0 {
            let q = r0 / r1;
            (r0, r1) = (r1, r0 - q * r1);
            (t0, t1) = (t1, t0 - q * t1);
        }
        if r0 != 1 {
            return None;
        }
        Some(t0.rem_euclid(self.p as i128) as u64)
    }

    /// v mod p for a signed integer (branch-free in the sign).
    #[inline]
    pub fn reduce_i64(&self, v: i64) -> u64 {
        let r = self.reduce(v.unsigned_abs());
        let negative = ((v >> 63) as u64) & ((r != 0) as u64).wrapping_neg();
        r ^ ((r ^ (self.p - r)) & negative)
    }

    /// v mod p for a small signed integer, |v| < p (errors, ternary values):
    /// no reduction, branch-free.
    #[inline]
    pub fn reduce_small(&self, v: i64) -> u64 {
        (v as u64).wrapping_add(self.p & ((v >> 63) as u64))
    }

    /// v mod p for an integral f64 of any magnitude, exactly: v = m·2^e with
    /// a 53-bit integer mantissa m, so v mod p = (m mod p)(2^e mod p).
    /// Non-finite input maps to 0 (callers reject it before).
    pub fn reduce_f64(&self, v: f64) -> u64 {
        if !v.is_finite() {
            return 0;
        }
        let a = v.abs();
        let r = if a < 9.007_199_254_740_992e15 {
            self.reduce(a as u64)
        } else {
            let bits = a.to_bits();
            let exp = ((bits >> 52) & 0x7ff) as i64 - 1075;
            let mant = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
            // a ≥ 2^53 so exp ≥ 1 here.
            self.mul(self.reduce(mant), self.pow(2, exp.max(0) as u64))
        };
        if v < 0.0 { self.neg(r) } else { r }
    }

    /// The representative of x (< p) in (−p/2, p/2].
    #[inline]
    pub fn center(&self, x: u64) -> i64 {
        if x > self.p / 2 {
            x as i64 - self.p as i64
        } else {
            x as i64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn barrett_matches_rem(p in 2u64..(1u64 << 62), x in any::<u128>()) {
            let m = Modulus::new(p).unwrap();
            prop_assert_eq!(m.reduce_u128(x) as u128, x % p as u128);
        }

        #[test]
        fn word_barrett_matches_rem(p in 2u64..(1u64 << 62), x in any::<u64>()) {
            prop_assert_eq!(Modulus::new(p).unwrap().reduce(x), x % p);
        }

        #[test]
        fn shoup_matches_mul(p in 2u64..(1u64 << 62), x in any::<u64>(), w in any::<u64>()) {
            let m = Modulus::new(p).unwrap();
            prop_assert_eq!(m.mul_shoup(x, m.shoup(w)), ((x as u128 * (w % p) as u128) % p as u128) as u64);
        }

        #[test]
        fn f64_reduction_is_exact(p in 3u64..(1u64 << 62), m in 1u64..(1u64 << 53), e in 0u32..200, neg in any::<bool>()) {
            let md = Modulus::new(p).unwrap();
            let v = (m as f64) * 2f64.powi(e as i32) * if neg { -1.0 } else { 1.0 };
            let expect = md.mul(md.reduce(m), md.pow(2, e as u64));
            let expect = if neg { md.neg(expect) } else { expect };
            prop_assert_eq!(md.reduce_f64(v), expect);
        }

        #[test]
        fn signed_reductions_match_rem(p in 2u64..(1u64 << 62), v in any::<i64>()) {
            let m = Modulus::new(p).unwrap();
            let expect = (v as i128).rem_euclid(p as i128) as u64;
            prop_assert_eq!(m.reduce_i64(v), expect);
            let small = v % p as i64;
            prop_assert_eq!(m.reduce_small(small), (small as i128).rem_euclid(p as i128) as u64);
        }

        #[test]
        fn inverse_inverts(p in 3u64..(1u64 << 62), a in 1u64..u64::MAX) {
            let m = Modulus::new(p).unwrap();
            if let Some(i) = m.inv(a) {
                prop_assert_eq!(m.mul(i, a), 1);
            }
        }
    }

    #[test]
    fn rejects_out_of_range() {
        assert!(Modulus::new(1).is_none());
        assert!(Modulus::new(1 << 62).is_none());
        assert_eq!(Modulus::new(17).unwrap().center(16), -1);
    }
}
