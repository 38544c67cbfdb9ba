//! Taylor-mode jets: truncated power series in one variable (time), for the
//! exact derivatives that flatness needs (references up to z^(γ), the
//! self-check d/dt Φ(z̄) = f(Φ, Ψ)) without symbolic algebra or finite
//! differences.
//!
//! A jet of order n holds the Taylor coefficients c₀..cₙ of a function at a
//! point (cₖ = f⁽ᵏ⁾/k!). Operations between jets of different orders truncate
//! to the shorter one, which is always exact. Smooth maps are written once over
//! [`Real`] and run with `f64` (values) or [`Jet`] (values and derivatives).

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number smooth maps (dynamics, Φ, Ψ, references) are written over: `f64`
/// for plain evaluation, [`Jet`] for derivatives. Unlike `Scalar` it has
/// division and transcendental functions, so it is plant-side / design-time only.
/// The functions carry num-traits' `Float` names; `Real` is not `Float`
/// itself, which needs `Copy` (a jet is a heap-allocated series). Constants
/// go on the right (`x * 2.0`, `-x + 1.0`); `flat_system!` moves them there.
pub trait Real:
    Clone
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The plain value (a jet's constant term), for guards and comparisons.
    fn value(&self) -> f64;
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// tan = sin / cos.
    fn tan(self) -> Self {
        self.clone().sin() / self.cos()
    }
    /// exp.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Four-quadrant arctangent of `self / x` (self is y).
    fn atan2(self, x: Self) -> Self;
    /// arctangent.
    fn atan(self) -> Self;
    /// 1 / self.
    fn recip(self) -> Self;
    /// Integer power (negative powers divide).
    fn powi(self, n: i32) -> Self;
    /// Real power exp(p ln self) (self > 0).
    fn powf(self, p: f64) -> Self {
        (self.ln() * p).exp()
    }
    /// |self|: self or −self by the sign of the value (not smooth at 0).
    fn abs(self) -> Self {
        if self.value() < 0.0 { -self } else { self }
    }
    /// √(self² + other²).
    fn hypot(self, other: Self) -> Self {
        (self.clone() * self + other.clone() * other).sqrt()
    }
}

impl Real for f64 {
    fn value(&self) -> f64 {
        *self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn atan(self) -> Self {
        f64::atan(self)
    }
    fn recip(self) -> Self {
        f64::recip(self)
    }
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn hypot(self, other: Self) -> Self {
        f64::hypot(self, other)
    }
}

/// A truncated Taylor series c₀ + c₁ t + … + cₙ tⁿ (coefficients, not
/// derivatives: cₖ = f⁽ᵏ⁾(t₀)/k!).
#[derive(Debug, Clone, PartialEq)]
pub struct Jet {
    coeffs: Vec<f64>,
}

impl Jet {
    /// A jet from its Taylor coefficients; an empty list is the order-0 zero.
    pub fn from_coeffs(mut coeffs: Vec<f64>) -> Self {
        if coeffs.is_empty() {
            coeffs.push(0.0);
        }
        Jet { coeffs }
    }

    /// The constant `value`, carried to `order`.
    pub fn constant(value: f64, order: usize) -> Self {
        let mut coeffs = vec![0.0; order + 1];
        coeffs[0] = value;
        Jet { coeffs }
    }

    /// The independent variable itself at `t0`: t₀ + 1·(t − t₀).
    pub fn variable(t0: f64, order: usize) -> Self {
        let mut jet = Jet::constant(t0, order);
        if order > 0 {
            jet.coeffs[1] = 1.0;
        }
        jet
    }

    /// Highest power held.
    pub fn order(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// The Taylor coefficients c₀..cₙ.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The k-th derivative at the expansion point (k!·cₖ); `None` past the order.
    pub fn derivative(&self, k: usize) -> Option<f64> {
        let c = self.coeffs.get(k)?;
        Some(c * (1..=k).map(|i| i as f64).product::<f64>())
    }

    /// The jet of the time derivative (one order shorter; order 0 gives 0).
    pub fn differentiate(&self) -> Jet {
        Jet::from_coeffs(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| k as f64 * c)
                .collect(),
        )
    }

    /// The antiderivative with constant term `c0` (one order longer).
    pub fn integrate(&self, c0: f64) -> Jet {
        let mut coeffs = Vec::with_capacity(self.coeffs.len() + 1);
        coeffs.push(c0);
        coeffs.extend(
            self.coeffs
                .iter()
                .enumerate()
                .map(|(k, c)| c / (k as f64 + 1.0)),
        );
        Jet { coeffs }
    }

    /// Cut to `order` (no-op if already shorter).
    pub fn truncate(mut self, order: usize) -> Jet {
        self.coeffs.truncate(order + 1);
        self
    }

    fn zip_with(&self, other: &Jet, f: impl Fn(f64, f64) -> f64) -> Jet {
        Jet {
            coeffs: self
                .coeffs
                .iter()
                .zip(&other.coeffs)
                .map(|(a, b)| f(*a, *b))
                .collect(),
        }
    }

    fn map(mut self, f: impl Fn(f64) -> f64) -> Jet {
        self.coeffs.iter_mut().for_each(|c| *c = f(*c));
        self
    }

    /// sin and cos together (they share one recurrence).
    pub fn sin_cos(&self) -> (Jet, Jet) {
        let a = &self.coeffs;
        let n = a.len();
        let (mut s, mut c) = (vec![0.0; n], vec![0.0; n]);
        (s[0], c[0]) = a[0].sin_cos();
        for k in 1..n {
            let (mut sk, mut ck) = (0.0, 0.0);
            for j in 1..=k {
                sk += j as f64 * a[j] * c[k - j];
                ck -= j as f64 * a[j] * s[k - j];
            }
            s[k] = sk / k as f64;
            c[k] = ck / k as f64;
        }
        (Jet { coeffs: s }, Jet { coeffs: c })
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, rhs: Jet) -> Jet {
        self.zip_with(&rhs, |a, b| a + b)
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, rhs: Jet) -> Jet {
        self.zip_with(&rhs, |a, b| a - b)
    }
}

impl Mul for Jet {
    type Output = Jet;
    /// Cauchy product.
    fn mul(self, rhs: Jet) -> Jet {
        let n = self.coeffs.len().min(rhs.coeffs.len());
        let (a, b) = (&self.coeffs, &rhs.coeffs);
        Jet {
            coeffs: (0..n)
                .map(|k| (0..=k).map(|j| a[j] * b[k - j]).sum())
                .collect(),
        }
    }
}

impl Div for Jet {
    type Output = Jet;
    /// c = a / b from a = b·c, solved order by order.
    fn div(self, rhs: Jet) -> Jet {
        let n = self.coeffs.len().min(rhs.coeffs.len());
        let (a, b) = (&self.coeffs, &rhs.coeffs);
        let mut c = vec![0.0; n];
        for k in 0..n {
            let acc: f64 = (1..=k).map(|j| b[j] * c[k - j]).sum();
            c[k] = (a[k] - acc) / b[0];
        }
        Jet { coeffs: c }
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        self.map(|c| -c)
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    fn add(mut self, rhs: f64) -> Jet {
        self.coeffs[0] += rhs;
        self
    }
}

impl Sub<f64> for Jet {
    type Output = Jet;
    fn sub(mut self, rhs: f64) -> Jet {
        self.coeffs[0] -= rhs;
        self
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    fn mul(self, rhs: f64) -> Jet {
        self.map(|c| c * rhs)
    }
}

impl Div<f64> for Jet {
    type Output = Jet;
    fn div(self, rhs: f64) -> Jet {
        self.map(|c| c / rhs)
    }
}

impl Real for Jet {
    fn value(&self) -> f64 {
        self.coeffs[0]
    }

    fn sin(self) -> Self {
        self.sin_cos().0
    }

    fn cos(self) -> Self {
        self.sin_cos().1
    }

    /// e' = a' e.
    fn exp(self) -> Self {
        let a = &self.coeffs;
        let mut e = vec![0.0; a.len()];
        e[0] = a[0].exp();
        for k in 1..a.len() {
            let acc: f64 = (1..=k).map(|j| j as f64 * a[j] * e[k - j]).sum();
            e[k] = acc / k as f64;
        }
        Jet { coeffs: e }
    }

    /// ln a = ln a₀ + ∫ a'/a.
    fn ln(self) -> Self {
        let order = self.order();
        let c0 = self.coeffs[0].ln();
        (self.differentiate() / self.truncate(order.saturating_sub(1)))
            .integrate(c0)
            .truncate(order)
    }

    /// r² = a, solved order by order.
    fn sqrt(self) -> Self {
        let a = &self.coeffs;
        let mut r = vec![0.0; a.len()];
        r[0] = a[0].sqrt();
        for k in 1..a.len() {
            let acc: f64 = (1..k).map(|j| r[j] * r[k - j]).sum();
            r[k] = (a[k] - acc) / (2.0 * r[0]);
        }
        Jet { coeffs: r }
    }

    /// θ = θ₀ + ∫ (x y' − y x') / (x² + y²).
    fn atan2(self, x: Self) -> Self {
        let order = self.order().min(x.order());
        let c0 = self.coeffs[0].atan2(x.coeffs[0]);
        if order == 0 {
            return Jet::constant(c0, 0);
        }
        let (y, x) = (self.truncate(order), x.truncate(order));
        let low = order - 1;
        let num = x.clone().truncate(low) * y.differentiate()
            - y.clone().truncate(low) * x.differentiate();
        let den = (x.clone() * x + y.clone() * y).truncate(low);
        (num / den).integrate(c0)
    }

    fn atan(self) -> Self {
        let order = self.order();
        self.atan2(Jet::constant(1.0, order))
    }

    fn recip(self) -> Self {
        let order = self.order();
        Jet::constant(1.0, order) / self
    }

    /// Repeated squaring; negative powers through [`Real::recip`].
    fn powi(self, n: i32) -> Self {
        let mut base = if n < 0 { self.recip() } else { self };
        let mut result = Jet::constant(1.0, base.order());
        let mut e = n.unsigned_abs();
        while e > 0 {
            if e & 1 == 1 {
                result = result * base.clone();
            }
            base = base.clone() * base;
            e >>= 1;
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ORDER: usize = 6;

    fn t(t0: f64) -> Jet {
        Jet::variable(t0, ORDER)
    }

    /// Derivatives of `jet` against a closed form `d(k)` of the k-th derivative.
    fn assert_derivatives(jet: &Jet, d: impl Fn(usize) -> f64) {
        for k in 0..=jet.order() {
            let got = jet.derivative(k).unwrap_or(f64::NAN);
            let want = d(k);
            assert!(
                (got - want).abs() <= 1e-11 * (1.0 + want.abs()),
                "derivative {k}: got {got}, want {want}"
            );
        }
    }

    #[test]
    fn sin_and_cos_have_the_cyclic_derivatives() {
        let t0 = 0.7;
        assert_derivatives(&t(t0).sin(), |k| {
            (t0 + k as f64 * std::f64::consts::FRAC_PI_2).sin()
        });
        assert_derivatives(&t(t0).cos(), |k| {
            (t0 + k as f64 * std::f64::consts::FRAC_PI_2).cos()
        });
    }

    #[test]
    fn exp_of_a_scaled_variable() {
        let t0 = 0.3;
        assert_derivatives(&(t(t0) * 2.0).exp(), |k| {
            2f64.powi(k as i32) * (2.0 * t0).exp()
        });
    }

    #[test]
    fn sqrt_ln_recip_and_powi_match_closed_forms() {
        let t0 = 1.7;
        // d^k/dt^k t^(1/2) = Π_{i<k} (1/2 − i) t^(1/2 − k)
        let falling = |p: f64, k: usize| (0..k).map(|i| p - i as f64).product::<f64>();
        assert_derivatives(&t(t0).sqrt(), |k| falling(0.5, k) * t0.powf(0.5 - k as f64));
        assert_derivatives(&t(t0).recip(), |k| {
            falling(-1.0, k) * t0.powf(-1.0 - k as f64)
        });
        assert_derivatives(&t(t0).powi(3), |k| {
            falling(3.0, k) * t0.powf(3.0 - k as f64)
        });
        assert_derivatives(&t(t0).powi(-2), |k| {
            falling(-2.0, k) * t0.powf(-2.0 - k as f64)
        });
        let ln = t(t0).ln();
        assert_eq!(ln.order(), ORDER);
        assert_derivatives(&ln, |k| {
            if k == 0 {
                t0.ln()
            } else {
                falling(-1.0, k - 1) * t0.powf(-(k as f64))
            }
        });
    }

    #[test]
    fn atan2_of_a_circle_is_the_angle_in_every_quadrant() {
        for t0 in [0.2, 2.0, 3.5, 5.5] {
            let (s, c) = t(t0).sin_cos();
            let angle = (s * 3.0).atan2(c * 3.0);
            let wrapped = t0.sin().atan2(t0.cos());
            assert_derivatives(&angle, |k| match k {
                0 => wrapped,
                1 => 1.0,
                _ => 0.0,
            });
        }
    }

    #[test]
    fn division_inverts_multiplication() {
        let a = t(0.4).exp() + 1.0;
        let b = t(0.4).sin() + 2.0;
        let back = (a.clone() * b.clone()) / b;
        for (x, y) in back.coeffs().iter().zip(a.coeffs()) {
            assert!((x - y).abs() < 1e-13);
        }
    }

    #[test]
    fn mixed_orders_truncate_to_the_shorter() {
        let long = t(1.0);
        let short = Jet::variable(1.0, 2);
        assert_eq!((long.clone() * short.clone()).order(), 2);
        assert_eq!(long.differentiate().order(), ORDER - 1);
        assert_eq!(Jet::constant(2.0, 0).differentiate().coeffs(), &[0.0]);
        assert_eq!(short.derivative(3), None);
    }
}
