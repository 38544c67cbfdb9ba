//! Quantized fixed point: what an integer-based encrypted controller sees.
//!
//! A value is an i64 word `raw` standing for raw·2^-f, with the number of
//! fractional bits f carried at runtime (so a CLI option can choose it).
//! Quantization and every product round to nearest (error ≤ 2^-(f+1));
//! products are exact in i128 before the one rounding; overflow is a
//! [`Fault`] naming the operation, never a wrap. Its analytic error bound is
//! [`Bound`](super::Bound) under [`NoiseModel::fixed_point`](super::NoiseModel::fixed_point).

use super::noise::EXACT_INTEGER_LIMIT;
use super::{Fault, Scalar};

/// Implements the `Scalar` operator set (`+ - *` by value and by reference,
/// unary `-`, `+ - *` with an `f64` on the right) by forwarding to the
/// inherent methods `add_ref`, `sub_ref`, `mul_ref`, `neg_ref`, `add_const`,
/// `sub_const`, `mul_const`.
macro_rules! forward_scalar_ops {
    ($t:ty) => {
        impl ::std::ops::Add for $t {
            type Output = $t;
            fn add(self, rhs: $t) -> $t {
                self.add_ref(&rhs)
            }
        }
        impl<'a> ::std::ops::Add<&'a $t> for $t {
            type Output = $t;
            fn add(self, rhs: &'a $t) -> $t {
                self.add_ref(rhs)
            }
        }
        impl ::std::ops::Sub for $t {
            type Output = $t;
            fn sub(self, rhs: $t) -> $t {
                self.sub_ref(&rhs)
            }
        }
        impl<'a> ::std::ops::Sub<&'a $t> for $t {
            type Output = $t;
            fn sub(self, rhs: &'a $t) -> $t {
                self.sub_ref(rhs)
            }
        }
        impl ::std::ops::Mul for $t {
            type Output = $t;
            fn mul(self, rhs: $t) -> $t {
                self.mul_ref(&rhs)
            }
        }
        impl<'a> ::std::ops::Mul<&'a $t> for $t {
            type Output = $t;
            fn mul(self, rhs: &'a $t) -> $t {
                self.mul_ref(rhs)
            }
        }
        impl ::std::ops::Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                self.neg_ref()
            }
        }
        impl ::std::ops::Add<f64> for $t {
            type Output = $t;
            fn add(self, c: f64) -> $t {
                self.add_const(c)
            }
        }
        impl ::std::ops::Sub<f64> for $t {
            type Output = $t;
            fn sub(self, c: f64) -> $t {
                self.sub_const(c)
            }
        }
        impl ::std::ops::Mul<f64> for $t {
            type Output = $t;
            fn mul(self, c: f64) -> $t {
                self.mul_const(c)
            }
        }
    };
}
pub(crate) use forward_scalar_ops;

/// A fixed-point number raw·2^-f, or the fault that prevented computing it.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixed(Result<Word, Fault>);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Word {
    raw: i64,
    frac_bits: u32,
}

/// Most fractional bits a word can carry (the sign and one integer bit remain).
pub const MAX_FRAC_BITS: u32 = 62;

/// `c·2^f` rounded to nearest as an i64, or why not.
fn quantize(op: &'static str, c: f64, frac_bits: u32) -> Result<i64, Fault> {
    if frac_bits > MAX_FRAC_BITS {
        return Err(Fault::new(
            op,
            format!("{frac_bits} fractional bits exceed {MAX_FRAC_BITS}"),
        ));
    }
    if !c.is_finite() {
        return Err(Fault::new(op, format!("{c} is not a finite number")));
    }
    // Scaling by a power of two and rounding are exact in f64.
    let scaled = (c * (frac_bits as f64).exp2()).round();
    if scaled < -(63f64.exp2()) || scaled >= 63f64.exp2() {
        return Err(Fault::new(
            op,
            format!("{c} overflows an i64 word with {frac_bits} fractional bits"),
        ));
    }
    Ok(scaled as i64)
}

/// p·2^-f rounded to nearest (ties up): the one rounding of a product.
fn round_shift(p: i128, frac_bits: u32) -> i128 {
    if frac_bits == 0 {
        p
    } else {
        // floor(p/2^f) plus the first dropped bit: (p + 2^(f-1)) >> f
        // without the addition that could overflow.
        (p >> frac_bits) + ((p >> (frac_bits - 1)) & 1)
    }
}

fn narrow(op: &'static str, v: i128) -> Result<i64, Fault> {
    i64::try_from(v).map_err(|_| Fault::new(op, "result overflows the i64 word"))
}

impl Fixed {
    /// `x` rounded to the nearest multiple of 2^-`frac_bits`; NaN, infinite
    /// or too large inputs give a faulted value (op `"quantize"`).
    pub fn from_f64(x: f64, frac_bits: u32) -> Fixed {
        Fixed(quantize("quantize", x, frac_bits).map(|raw| Word { raw, frac_bits }))
    }

    /// The value raw·2^-`frac_bits` (faulted if `frac_bits` > 62).
    pub fn from_raw(raw: i64, frac_bits: u32) -> Fixed {
        if frac_bits > MAX_FRAC_BITS {
            return Fixed(Err(Fault::new(
                "from_raw",
                format!("{frac_bits} fractional bits exceed {MAX_FRAC_BITS}"),
            )));
        }
        Fixed(Ok(Word { raw, frac_bits }))
    }

    /// The quantum 2^-f of `frac_bits` fractional bits.
    pub fn quantum(frac_bits: u32) -> f64 {
        (-(frac_bits as f64)).exp2()
    }

    /// The stored integer word, or the fault.
    pub fn raw(&self) -> Result<i64, Fault> {
        self.0.as_ref().map(|w| w.raw).map_err(Clone::clone)
    }

    /// The number of fractional bits (`None` for a faulted value).
    pub fn frac_bits(&self) -> Option<u32> {
        self.0.as_ref().ok().map(|w| w.frac_bits)
    }

    /// The value as f64 (exact up to f64 rounding of words beyond 2^53).
    pub fn to_f64(&self) -> Result<f64, Fault> {
        self.0
            .as_ref()
            .map(|w| w.raw as f64 * Fixed::quantum(w.frac_bits))
            .map_err(Clone::clone)
    }

    /// Both words, checked to share their fractional bits.
    fn pair(op: &'static str, a: &Fixed, b: &Fixed) -> Result<(Word, Word), Fault> {
        let (a, b) = (a.0.clone()?, b.0.clone()?);
        if a.frac_bits != b.frac_bits {
            return Err(Fault::new(
                op,
                format!("mixed fractional bits {} and {}", a.frac_bits, b.frac_bits),
            ));
        }
        Ok((a, b))
    }

    fn add_ref(&self, rhs: &Fixed) -> Fixed {
        Fixed(Fixed::pair("add", self, rhs).and_then(|(a, b)| {
            let raw = a
                .raw
                .checked_add(b.raw)
                .ok_or_else(|| Fault::new("add", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn sub_ref(&self, rhs: &Fixed) -> Fixed {
        Fixed(Fixed::pair("sub", self, rhs).and_then(|(a, b)| {
            let raw = a
                .raw
                .checked_sub(b.raw)
                .ok_or_else(|| Fault::new("sub", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn mul_ref(&self, rhs: &Fixed) -> Fixed {
        Fixed(Fixed::pair("mul", self, rhs).and_then(|(a, b)| {
            let p = a.raw as i128 * b.raw as i128;
            let raw = narrow("mul", round_shift(p, a.frac_bits))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn neg_ref(&self) -> Fixed {
        Fixed(self.0.clone().and_then(|a| {
            let raw = a
                .raw
                .checked_neg()
                .ok_or_else(|| Fault::new("neg", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn offset(&self, op: &'static str, c: f64) -> Fixed {
        Fixed(self.0.clone().and_then(|a| {
            let k = quantize(op, c, a.frac_bits)?;
            let raw = a
                .raw
                .checked_add(k)
                .ok_or_else(|| Fault::new(op, "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn add_const(&self, c: f64) -> Fixed {
        self.offset("add_const", c)
    }

    fn sub_const(&self, c: f64) -> Fixed {
        self.offset("sub_const", -c)
    }

    /// Small integers multiply the word exactly; other constants are
    /// quantized to the value's fractional bits and the product rounded once.
    fn mul_const(&self, c: f64) -> Fixed {
        Fixed::scaled_sum("mul_const", &[c], &[self])
    }
}

forward_scalar_ops!(Fixed);

impl Scalar for Fixed {
    fn from_fault(fault: Fault) -> Self {
        Fixed(Err(fault))
    }

    fn fault(&self) -> Option<Fault> {
        self.0.as_ref().err().cloned()
    }

    /// Exact i128 sum of exact products, rounded once.
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        if let Err(f) = super::check_lengths("dot", a.len(), b.len()) {
            return Self::from_fault(f);
        }
        let result = (|| {
            let mut frac_bits = None;
            let mut acc = 0i128;
            for (x, y) in a.iter().zip(b) {
                let (x, y) = Fixed::pair("dot", x, y)?;
                if frac_bits.is_some_and(|f| f != x.frac_bits) {
                    return Err(Fault::new("dot", "mixed fractional bits"));
                }
                frac_bits = Some(x.frac_bits);
                acc = acc
                    .checked_add(x.raw as i128 * y.raw as i128)
                    .ok_or_else(|| Fault::new("dot", "sum overflows the i128 accumulator"))?;
            }
            // The slices are non-empty, so `frac_bits` was set.
            let frac_bits = frac_bits.unwrap_or(0);
            Ok(Word {
                raw: narrow("dot", round_shift(acc, frac_bits))?,
                frac_bits,
            })
        })();
        Fixed(result)
    }

    /// Exact when every constant is a small integer; otherwise constants are
    /// quantized and the exact i128 sum rounded once.
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        Fixed::scaled_sum("dot_const", c, b)
    }
}

impl Fixed {
    /// Σ cᵢ·bᵢ for `dot_const` and `mul_const` (faults named `op`).
    fn scaled_sum(op: &'static str, c: &[f64], b: &[&Fixed]) -> Fixed {
        if let Err(f) = super::check_lengths(op, c.len(), b.len()) {
            return Fixed::from_fault(f);
        }
        let integers = c
            .iter()
            .all(|k| k.fract() == 0.0 && k.abs() <= EXACT_INTEGER_LIMIT);
        let result = (|| {
            let mut frac_bits = None;
            let mut acc = 0i128;
            for (&k, y) in c.iter().zip(b) {
                let y = y.0.clone()?;
                if frac_bits.is_some_and(|f| f != y.frac_bits) {
                    return Err(Fault::new(op, "mixed fractional bits"));
                }
                frac_bits = Some(y.frac_bits);
                let k = if integers {
                    k as i128
                } else {
                    quantize(op, k, y.frac_bits)? as i128
                };
                acc = acc
                    .checked_add(y.raw as i128 * k)
                    .ok_or_else(|| Fault::new(op, "sum overflows the i128 accumulator"))?;
            }
            // The slices are non-empty, so `frac_bits` was set.
            let frac_bits = frac_bits.unwrap_or(0);
            let acc = if integers {
                acc
            } else {
                round_shift(acc, frac_bits)
            };
            Ok(Word {
                raw: narrow(op, acc)?,
                frac_bits,
            })
        })();
        Fixed(result)
    }
}
