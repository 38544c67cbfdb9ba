//! Fixed point: rounding, overflow faults, and the analytic bound
//! (`Bound` under `NoiseModel::fixed_point`) holding on random circuits.

mod common;

use std::sync::Arc;

use common::circuit::{circuit, inputs};
use flatcrypt::scalar::noise::EXACT_INTEGER_LIMIT;
use flatcrypt::scalar::{Bound, Fixed, NoiseModel, Scalar};
use proptest::prelude::*;

fn fixed_inputs(xs: &[f64], f: u32) -> Vec<Fixed> {
    xs.iter().map(|&x| Fixed::from_f64(x, f)).collect()
}

fn bound_inputs(xs: &[f64], f: u32) -> Vec<Bound> {
    let model = Arc::new(NoiseModel::fixed_point(f).expect("f ≤ 62"));
    xs.iter().map(|&x| Bound::fresh_value(&model, x)).collect()
}

fn exact_integer(c: f64) -> bool {
    c.fract() == 0.0 && c.abs() <= EXACT_INTEGER_LIMIT
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn random_circuits_stay_within_the_fixed_point_bound(
        c in circuit(4), xs in inputs(), f in 8u32..=30,
    ) {
        let clear: f64 = c.eval(&xs);
        let bound = c.eval(&bound_inputs(&xs, f));
        // A bound that could overflow the word is a fault; skip those.
        prop_assume!(bound.fault().is_none());
        let fixed = c.eval(&fixed_inputs(&xs, f)).to_f64().expect("the bound excludes overflow");
        let eps = bound.error().unwrap();
        let nu = bound.magnitude().unwrap();
        // The f64 reference has its own rounding, ~1e-16 relative.
        let slack = 1e-13 * (1.0 + nu);
        prop_assert!((fixed - clear).abs() <= eps + slack,
            "fixed {fixed} vs clear {clear}: |Δ| = {:e} > ε = {eps:e}", (fixed - clear).abs());
        prop_assert!(clear.abs() <= nu * (1.0 + 1e-12) + 1e-300, "ν = {nu} < |{clear}|");
        prop_assert_eq!(bound.nominal().unwrap().to_bits(), clear.to_bits());
        prop_assert_eq!(bound.depth().unwrap(), c.depth(&exact_integer, false));
    }

    #[test]
    fn the_bound_shrinks_with_more_fractional_bits(c in circuit(4), xs in inputs(), f in 8u32..=28) {
        let coarse = c.eval(&bound_inputs(&xs, f));
        let fine = c.eval(&bound_inputs(&xs, f + 2));
        prop_assume!(coarse.fault().is_none() && fine.fault().is_none());
        let (coarse, fine) = (coarse.error().unwrap(), fine.error().unwrap());
        prop_assert!(coarse.is_finite() && fine.is_finite() && fine >= 0.0);
        prop_assert!(fine <= coarse, "ε({}) = {fine:e} > ε({f}) = {coarse:e}", f + 2);
    }

    #[test]
    fn quantization_rounds_to_nearest(x in -1e6f64..1e6, f in 0u32..=40) {
        let q = Fixed::from_f64(x, f).to_f64().unwrap();
        prop_assert!((q - x).abs() <= Fixed::quantum(f) / 2.0);
    }

    #[test]
    fn a_product_costs_at_most_the_per_op_bound(x in -100f64..100.0, y in -100f64..100.0, f in 1u32..=30) {
        let (a, b) = (Fixed::from_f64(x, f), Fixed::from_f64(y, f));
        let u = Fixed::quantum(f) / 2.0;
        let got = (a * &b).to_f64().unwrap();
        // |a|ε_b + |b|ε_a + ε_aε_b + 2^-(f+1), ε = 2^-(f+1) per quantization
        let bound = x.abs() * u + y.abs() * u + u * u + u;
        prop_assert!((got - x * y).abs() <= bound * (1.0 + 1e-12));
    }
}

#[test]
fn overflow_is_a_fault_naming_the_operation() {
    let big = Fixed::from_f64(2f64.powi(20), 30);
    let product = big.clone() * &big;
    assert_eq!(product.fault().map(|f| f.op), Some("mul"));
    let max = Fixed::from_raw(i64::MAX, 0);
    assert_eq!(
        (max.clone() + Fixed::from_raw(1, 0)).fault().map(|f| f.op),
        Some("add")
    );
    assert_eq!(
        (-Fixed::from_raw(i64::MIN, 0)).fault().map(|f| f.op),
        Some("neg")
    );
    assert_eq!((max.clone() + 1.0).fault().map(|f| f.op), Some("add_const"));
    assert_eq!((max * 3.0).fault().map(|f| f.op), Some("mul_const"));
    assert_eq!(
        Fixed::from_f64(1e30, 20).fault().map(|f| f.op),
        Some("quantize")
    );
}

#[test]
fn bad_inputs_are_faults_not_panics() {
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(Fixed::from_f64(x, 16).fault().is_some());
        assert!((Fixed::from_f64(1.0, 16) * x).fault().is_some());
    }
    assert!(Fixed::from_f64(1.0, 63).fault().is_some());
    assert!(Fixed::from_raw(1, 63).fault().is_some());
    assert!(Fixed::dot(&[], &[]).fault().is_some());
}

#[test]
fn mixed_fractional_bits_are_a_fault() {
    let sum = Fixed::from_f64(1.0, 16) + Fixed::from_f64(1.0, 20);
    let fault = sum.fault().expect("mixed bits");
    assert_eq!(fault.op, "add");
    assert!(fault.reason.contains("16") && fault.reason.contains("20"));
    let dot = Fixed::dot(&[&Fixed::from_f64(1.0, 16)], &[&Fixed::from_f64(1.0, 8)]);
    assert_eq!(dot.fault().map(|f| f.op), Some("dot"));
}

#[test]
fn a_fault_propagates_like_nan() {
    let bad = Fixed::from_f64(2f64.powi(20), 30) * Fixed::from_f64(2f64.powi(20), 30);
    let later = (bad + Fixed::from_f64(1.0, 30)) * 0.5 - 2.0;
    assert_eq!(later.fault().map(|f| f.op), Some("mul"));
    assert!(later.to_f64().is_err());
}

#[test]
fn integer_constants_multiply_exactly() {
    let x = Fixed::from_raw(12345, 10);
    assert_eq!((x.clone() * -3.0).raw().unwrap(), -37035);
    assert_eq!(
        Fixed::dot_const(&[2.0, 3.0], &[&x, &x]).raw().unwrap(),
        5 * 12345
    );
}

#[test]
fn dot_rounds_once() {
    // 3·(0.5 quantum products): rounding each would lose up to 1.5 quanta.
    let f = 4;
    let a = Fixed::from_raw(1, f); // 1/16
    let b = Fixed::from_raw(8, f); // 1/2
    let once = Fixed::dot(&[&a, &a, &a], &[&b, &b, &b]).to_f64().unwrap();
    assert!((once - 3.0 / 32.0).abs() <= Fixed::quantum(f) / 2.0);
}
