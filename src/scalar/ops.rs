//! The operator set of every scalar type, written once: `+ − ×` by value and
//! by reference, unary `−`, `+= −= ×=`, plain `f64` constants on either side,
//! `Sum`, and num-traits' `Zero`/`One` (which nalgebra's matrix products need).
//!
//! A ciphertext, a fixed-point word or a noise bound cannot be made from a
//! number alone (`zero()` has no context, no scale, no fractional bits), so
//! every type has a *constant* form: a plain f64 that has not met a value
//! yet. Constants combine in the clear; a constant meeting a value becomes a
//! constant operation on it (`c + x` is `x.add_const(c)`); adding the
//! constant 0 or multiplying by the constant 1 leaves the value as it is,
//! and multiplying by the constant 0 gives the constant 0 (unless the value
//! carries a fault, which wins). So `zero()`, `one()`, `Sum` of nothing and
//! nalgebra's `alpha = 1`, `beta = 0` cost nothing and are exact.

/// Implements the operator set for a scalar type `$t` from its inherent
/// methods, each called with operands that are *not* constants:
/// `add_value(self, &$t)`, `sub_value(self, &$t)`, `mul_value(self, &$t)`,
/// `neg_value(self)`, `add_const(self, f64)`, `sub_const(self, f64)`,
/// `mul_const(self, f64)`, plus `as_const(&self) -> Option<f64>` (the
/// constant form, finite), `constant(f64) -> $t` (a constant, or a fault
/// if not finite), `known_zero(&self) -> bool` (for `Zero::is_zero`: true
/// only for a value known to be 0) and `Scalar::fault` for a value's fault.
///
/// A type without a constant form (a test counter, say) returns `None` from
/// `as_const`.
#[macro_export]
macro_rules! scalar_ops {
    ($t:ty) => {
        impl $t {
            /// `self ∘ rhs` with the constant rules of `scalar::ops`.
            #[doc(hidden)]
            fn __binary(
                self,
                rhs: &$t,
                values: fn($t, &$t) -> $t,
                value_const: fn($t, f64) -> $t,
                const_value: fn(f64, $t) -> $t,
                consts: fn(f64, f64) -> f64,
            ) -> $t {
                match (self.as_const(), rhs.as_const()) {
                    (None, None) => values(self, rhs),
                    (None, Some(b)) => value_const(self, b),
                    (Some(a), None) => const_value(a, rhs.clone()),
                    (Some(a), Some(b)) => <$t>::constant(consts(a, b)),
                }
            }

            /// x + c, exactly x when c is the constant 0.
            #[doc(hidden)]
            fn __plus(self, c: f64) -> $t {
                if c == 0.0 { self } else { self.add_const(c) }
            }

            /// x·c: x when c = 1, the constant 0 when c = 0 (a fault wins).
            #[doc(hidden)]
            fn __times(self, c: f64) -> $t {
                if c == 1.0 {
                    self
                } else if c == 0.0 && $crate::scalar::Scalar::fault(&self).is_none() {
                    <$t>::constant(0.0)
                } else {
                    self.mul_const(c)
                }
            }
        }
        impl<'a> ::std::ops::Add<&'a $t> for $t {
            type Output = $t;
            fn add(self, rhs: &'a $t) -> $t {
                self.__binary(
                    rhs,
                    <$t>::add_value,
                    <$t>::__plus,
                    |a, x| x.__plus(a),
                    |a, b| a + b,
                )
            }
        }
        impl<'a> ::std::ops::Sub<&'a $t> for $t {
            type Output = $t;
            fn sub(self, rhs: &'a $t) -> $t {
                self.__binary(
                    rhs,
                    <$t>::sub_value,
                    |x, c| x.__plus(-c),
                    |a, x| x.neg_value().__plus(a),
                    |a, b| a - b,
                )
            }
        }
        impl<'a> ::std::ops::Mul<&'a $t> for $t {
            type Output = $t;
            fn mul(self, rhs: &'a $t) -> $t {
                self.__binary(
                    rhs,
                    <$t>::mul_value,
                    <$t>::__times,
                    |a, x| x.__times(a),
                    |a, b| a * b,
                )
            }
        }
        impl ::std::ops::Add for $t {
            type Output = $t;
            fn add(self, rhs: $t) -> $t {
                self + &rhs
            }
        }
        impl ::std::ops::Sub for $t {
            type Output = $t;
            fn sub(self, rhs: $t) -> $t {
                self - &rhs
            }
        }
        impl ::std::ops::Mul for $t {
            type Output = $t;
            fn mul(self, rhs: $t) -> $t {
                self * &rhs
            }
        }
        impl ::std::ops::Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                match self.as_const() {
                    Some(a) => <$t>::constant(-a),
                    None => self.neg_value(),
                }
            }
        }
        impl ::std::ops::Add<f64> for $t {
            type Output = $t;
            fn add(self, c: f64) -> $t {
                match self.as_const() {
                    Some(a) => <$t>::constant(a + c),
                    None => self.add_const(c),
                }
            }
        }
        impl ::std::ops::Sub<f64> for $t {
            type Output = $t;
            fn sub(self, c: f64) -> $t {
                match self.as_const() {
                    Some(a) => <$t>::constant(a - c),
                    None => self.sub_const(c),
                }
            }
        }
        impl ::std::ops::Mul<f64> for $t {
            type Output = $t;
            fn mul(self, c: f64) -> $t {
                match self.as_const() {
                    Some(a) => <$t>::constant(a * c),
                    None => self.mul_const(c),
                }
            }
        }
        impl ::std::ops::Add<$t> for f64 {
            type Output = $t;
            fn add(self, x: $t) -> $t {
                x + self
            }
        }
        impl ::std::ops::Sub<$t> for f64 {
            type Output = $t;
            fn sub(self, x: $t) -> $t {
                -x + self
            }
        }
        impl ::std::ops::Mul<$t> for f64 {
            type Output = $t;
            fn mul(self, x: $t) -> $t {
                x * self
            }
        }
        impl<'a> ::std::ops::AddAssign<&'a $t> for $t {
            fn add_assign(&mut self, rhs: &'a $t) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) + rhs;
            }
        }
        impl ::std::ops::AddAssign for $t {
            fn add_assign(&mut self, rhs: $t) {
                *self += &rhs;
            }
        }
        impl<'a> ::std::ops::SubAssign<&'a $t> for $t {
            fn sub_assign(&mut self, rhs: &'a $t) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) - rhs;
            }
        }
        impl ::std::ops::SubAssign for $t {
            fn sub_assign(&mut self, rhs: $t) {
                *self -= &rhs;
            }
        }
        impl<'a> ::std::ops::MulAssign<&'a $t> for $t {
            fn mul_assign(&mut self, rhs: &'a $t) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) * rhs;
            }
        }
        impl ::std::ops::MulAssign for $t {
            fn mul_assign(&mut self, rhs: $t) {
                *self *= &rhs;
            }
        }
        impl ::std::ops::AddAssign<f64> for $t {
            fn add_assign(&mut self, c: f64) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) + c;
            }
        }
        impl ::std::ops::SubAssign<f64> for $t {
            fn sub_assign(&mut self, c: f64) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) - c;
            }
        }
        impl ::std::ops::MulAssign<f64> for $t {
            fn mul_assign(&mut self, c: f64) {
                *self = ::std::mem::replace(self, <$t>::constant(0.0)) * c;
            }
        }
        impl ::std::iter::Sum for $t {
            /// The constant 0 for no terms, else the terms added in order.
            fn sum<I: Iterator<Item = $t>>(iter: I) -> $t {
                iter.fold(<$t>::constant(0.0), |acc, x| acc + x)
            }
        }
        impl<'a> ::std::iter::Sum<&'a $t> for $t {
            fn sum<I: Iterator<Item = &'a $t>>(iter: I) -> $t {
                iter.fold(<$t>::constant(0.0), |acc, x| acc + x)
            }
        }
        impl $crate::scalar::num_traits::Zero for $t {
            /// The constant 0 (no context needed: it materializes when it
            /// meets a value).
            fn zero() -> $t {
                <$t>::constant(0.0)
            }
            /// True only when the value is *known* to be zero: the
            /// constant 0 (or, where the type can tell, an exact zero).
            fn is_zero(&self) -> bool {
                self.known_zero()
            }
        }
        impl $crate::scalar::num_traits::One for $t {
            /// The constant 1.
            fn one() -> $t {
                <$t>::constant(1.0)
            }
        }
    };
}
