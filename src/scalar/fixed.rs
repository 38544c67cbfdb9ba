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

/// A fixed-point number raw·2^-f, a constant not yet quantized (it takes
/// the fractional bits of the first word it meets), or the fault that
/// prevented computing it.
#[derive(Debug, Clone)]
pub struct Fixed(Result<Num, Fault>);

/// A word, or a constant waiting for its fractional bits.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Num {
    Word(Word),
    Const(f64),
}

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
        Fixed::from_word(quantize("quantize", x, frac_bits).map(|raw| Word { raw, frac_bits }))
    }

    /// The value raw·2^-`frac_bits` (faulted if `frac_bits` > 62).
    pub fn from_raw(raw: i64, frac_bits: u32) -> Fixed {
        if frac_bits > MAX_FRAC_BITS {
            return Fixed::from_word(Err(Fault::new(
                "from_raw",
                format!("{frac_bits} fractional bits exceed {MAX_FRAC_BITS}"),
            )));
        }
        Fixed::from_word(Ok(Word { raw, frac_bits }))
    }

    /// The quantum 2^-f of `frac_bits` fractional bits.
    pub fn quantum(frac_bits: u32) -> f64 {
        (-(frac_bits as f64)).exp2()
    }

    /// The constant `c`, quantized to the fractional bits of the first word
    /// it meets (`zero()`, `one()` and `2.0 * x` are made of these); not
    /// finite gives a faulted value.
    pub fn constant(c: f64) -> Fixed {
        if c.is_finite() {
            Fixed(Ok(Num::Const(c)))
        } else {
            Fixed::from_fault(Fault::new(
                "constant",
                format!("{c} is not a finite number"),
            ))
        }
    }

    fn from_word(w: Result<Word, Fault>) -> Fixed {
        Fixed(w.map(Num::Word))
    }

    /// The word, or the fault; a constant has none (the operators never
    /// pass one here, they turn it into a constant operation first).
    fn word(&self, op: &'static str) -> Result<Word, Fault> {
        match &self.0 {
            Ok(Num::Word(w)) => Ok(*w),
            Ok(Num::Const(c)) => Err(Fault::new(
                op,
                format!("the constant {c} has no fractional bits until it meets a word"),
            )),
            Err(f) => Err(f.clone()),
        }
    }

    fn as_const(&self) -> Option<f64> {
        match self.0 {
            Ok(Num::Const(c)) => Some(c),
            _ => None,
        }
    }

    fn known_zero(&self) -> bool {
        self.to_f64() == Ok(0.0)
    }

    /// The stored integer word, or the fault (a constant has no word yet).
    pub fn raw(&self) -> Result<i64, Fault> {
        self.word("raw").map(|w| w.raw)
    }

    /// The number of fractional bits (`None` for a faulted value or a constant).
    pub fn frac_bits(&self) -> Option<u32> {
        self.word("frac_bits").ok().map(|w| w.frac_bits)
    }

    /// The value as f64 (exact up to f64 rounding of words beyond 2^53).
    pub fn to_f64(&self) -> Result<f64, Fault> {
        match &self.0 {
            Ok(Num::Word(w)) => Ok(w.raw as f64 * Fixed::quantum(w.frac_bits)),
            Ok(Num::Const(c)) => Ok(*c),
            Err(f) => Err(f.clone()),
        }
    }

    /// Both words, checked to share their fractional bits.
    fn pair(op: &'static str, a: &Fixed, b: &Fixed) -> Result<(Word, Word), Fault> {
        let (a, b) = (a.word(op)?, b.word(op)?);
        if a.frac_bits != b.frac_bits {
            return Err(Fault::new(
                op,
                format!("mixed fractional bits {} and {}", a.frac_bits, b.frac_bits),
            ));
        }
        Ok((a, b))
    }

    fn add_value(self, rhs: &Fixed) -> Fixed {
        Fixed::from_word(Fixed::pair("add", &self, rhs).and_then(|(a, b)| {
            let raw = a
                .raw
                .checked_add(b.raw)
                .ok_or_else(|| Fault::new("add", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn sub_value(self, rhs: &Fixed) -> Fixed {
        Fixed::from_word(Fixed::pair("sub", &self, rhs).and_then(|(a, b)| {
            let raw = a
                .raw
                .checked_sub(b.raw)
                .ok_or_else(|| Fault::new("sub", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn mul_value(self, rhs: &Fixed) -> Fixed {
        Fixed::from_word(Fixed::pair("mul", &self, rhs).and_then(|(a, b)| {
            let p = a.raw as i128 * b.raw as i128;
            let raw = narrow("mul", round_shift(p, a.frac_bits))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn neg_value(self) -> Fixed {
        Fixed::from_word(self.word("neg").and_then(|a| {
            let raw = a
                .raw
                .checked_neg()
                .ok_or_else(|| Fault::new("neg", "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn offset(&self, op: &'static str, c: f64) -> Fixed {
        Fixed::from_word(self.word(op).and_then(|a| {
            let k = quantize(op, c, a.frac_bits)?;
            let raw = a
                .raw
                .checked_add(k)
                .ok_or_else(|| Fault::new(op, "result overflows the i64 word"))?;
            Ok(Word { raw, ..a })
        }))
    }

    fn add_const(self, c: f64) -> Fixed {
        self.offset("add_const", c)
    }

    fn sub_const(self, c: f64) -> Fixed {
        self.offset("sub_const", -c)
    }

    /// Small integers multiply the word exactly; other constants are
    /// quantized to the value's fractional bits and the product rounded once.
    fn mul_const(self, c: f64) -> Fixed {
        Fixed::scaled_sum("mul_const", &[c], &[&self])
    }
}

crate::scalar_ops!(Fixed);

/// Equal values: words with the same bits and raw word, or a constant and
/// a word (or constant) of the same value.
impl PartialEq for Fixed {
    fn eq(&self, other: &Fixed) -> bool {
        match (&self.0, &other.0) {
            (Ok(Num::Word(a)), Ok(Num::Word(b))) => a == b,
            (Ok(_), Ok(_)) => self.to_f64() == other.to_f64(),
            (Err(a), Err(b)) => a == b,
            _ => false,
        }
    }
}

impl Scalar for Fixed {
    fn from_fault(fault: Fault) -> Self {
        Fixed(Err(fault))
    }

    fn fault(&self) -> Option<Fault> {
        self.0.as_ref().err().cloned()
    }

    /// Exact i128 sum of exact products, rounded once.
    fn dot(a: &[&Self], b: &[&Self]) -> Self {
        if a.iter().chain(b).any(|x| x.as_const().is_some()) {
            return super::fold_dot(a, b);
        }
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
        Fixed::from_word(result)
    }

    /// Exact when every constant is a small integer; otherwise constants are
    /// quantized and the exact i128 sum rounded once.
    fn dot_const(c: &[f64], b: &[&Self]) -> Self {
        if b.iter().any(|x| x.as_const().is_some()) {
            return super::fold_dot_const(c, b);
        }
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
                let y = y.word(op)?;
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
        Fixed::from_word(result)
    }
}
