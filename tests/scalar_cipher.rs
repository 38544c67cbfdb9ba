//! Ciphertexts against the noise-bound tracker on random polynomial
//! circuits: the decrypted result lies within the `Bound` prediction of the
//! f64 result, and `Bound` reports exactly the level the ciphertext has left.
//! Parameters are the small INSECURE test preset (speed), plus a few cases at
//! the paper's N = 2^14, Δ = 2^40.

mod common;

use common::circuit::{Circuit, circuit, inputs};
use flatcrypt::ckks::Params;
use flatcrypt::scalar::{
    Bound, Cipher, Clear, Decryption, Domain, Encrypted, FreshEncryption, NoiseModel, Predicted,
    Scalar,
};
use proptest::prelude::*;
use std::sync::{Mutex, OnceLock};

struct Setup {
    enc: Mutex<Encrypted>,
    predicted: Predicted,
}

fn setup(params: Params) -> Setup {
    let mut enc = Encrypted::from_seed_insecure(&params, [7; 32], 1, &[]).expect("keys");
    // Arithmetic against the worst-case bound: exact decryption (INSECURE).
    enc.set_decryption(Decryption::UnfloodedInsecure);
    let model = NoiseModel::from_params(&params, FreshEncryption::SecretKey).expect("model");
    Setup {
        enc: Mutex::new(enc),
        predicted: Predicted::new(model),
    }
}

fn small() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| setup(Params::insecure_test()))
}

fn paper() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| setup(Params::paper()))
}

/// (actual error, predicted bound, levels left by the ciphertext and by the
/// bound) for one circuit, or None when the bound predicts a failure.
fn run(s: &Setup, c: &Circuit, xs: &[f64]) -> Option<(f64, f64, usize, usize)> {
    run_then(s, c, xs, None)
}

/// As [`run`], the circuit's result then multiplied by a fresh `y` with
/// `mul_output` (a product the cloud returns as formed) when `y` is given.
fn run_then(
    s: &Setup,
    c: &Circuit,
    xs: &[f64],
    y: Option<f64>,
) -> Option<(f64, f64, usize, usize)> {
    let clear: Vec<f64> = xs
        .iter()
        .map(|&x| Clear::default().encode(&[x]).unwrap())
        .collect();
    let expected = c.eval(&clear) * y.unwrap_or(1.0);
    let mut predicted = s.predicted.clone();
    let bounds: Vec<Bound> = xs
        .iter()
        .map(|&x| predicted.encode(&[x]).unwrap())
        .collect();
    let mut bound = c.eval(&bounds);
    if let Some(y) = y {
        bound = bound.mul_output(&predicted.encode(&[y]).unwrap());
    }
    if bound.fault().is_some() {
        return None;
    }
    let mut enc = s.enc.lock().unwrap();
    let cts: Vec<Cipher> = xs.iter().map(|&x| enc.encode(&[x]).unwrap()).collect();
    let mut result = c.eval(&cts);
    if let Some(y) = y {
        result = result.mul_output(&enc.encode(&[y]).unwrap());
    }
    let got = enc
        .decode(&result)
        .unwrap_or_else(|e| panic!("the bound predicted success but the ciphertext failed: {e}"));
    Some((
        (got[0] - expected).abs(),
        bound.error().unwrap(),
        result.level().unwrap(),
        bound.level().unwrap(),
    ))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn ciphertexts_stay_within_the_predicted_bound(c in circuit(4), xs in inputs()) {
        if let Some((actual, predicted, level, predicted_level)) = run(small(), &c, &xs) {
            prop_assert!(actual <= predicted, "actual {actual:e} > predicted {predicted:e}");
            prop_assert_eq!(level, predicted_level);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// A product returned as formed (degree 3 when the circuit's result is
    /// a pending product, else whatever `*` gives) stays within its bound,
    /// and `Bound` takes the same path (same level).
    #[test]
    fn output_products_stay_within_the_predicted_bound(
        c in circuit(3),
        xs in inputs(),
        y in -2.0f64..2.0,
    ) {
        if let Some((actual, predicted, level, predicted_level)) = run_then(small(), &c, &xs, Some(y)) {
            prop_assert!(actual <= predicted, "actual {actual:e} > predicted {predicted:e}");
            prop_assert_eq!(level, predicted_level);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    #[test]
    fn at_the_papers_parameters_too(c in circuit(2), xs in inputs()) {
        if let Some((actual, predicted, level, predicted_level)) = run(paper(), &c, &xs) {
            prop_assert!(actual <= predicted, "actual {actual:e} > predicted {predicted:e}");
            prop_assert_eq!(level, predicted_level);
        }
    }
}

/// The bound must not be wildly pessimistic: the median of actual/predicted
/// over random circuits stays above 2^-10 (measured values go to docs/noise.md).
#[test]
fn the_prediction_is_not_wildly_pessimistic() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = (circuit(3), inputs());
    let mut ratios = Vec::new();
    while ratios.len() < 200 {
        let (c, xs) = strategy.new_tree(&mut runner).unwrap().current();
        if let Some((actual, predicted, _, _)) = run(small(), &c, &xs)
            && predicted > 0.0
        {
            ratios.push(actual / predicted);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    println!(
        "actual/predicted over {} circuits: median 2^{:.1}, max 2^{:.1}",
        ratios.len(),
        median.log2(),
        ratios.last().unwrap().log2()
    );
    assert!(
        median > 2f64.powi(-10),
        "median ratio 2^{:.1}",
        median.log2()
    );
}

/// A degree-3 output cannot be a factor again: the ciphertext and the bound
/// both report it, instead of the bound predicting a value the engine
/// cannot compute.
#[test]
fn an_output_product_is_not_multiplied_again() {
    let s = small();
    let mut predicted = s.predicted.clone();
    let b: Vec<Bound> = [0.5, -0.25, 0.75]
        .iter()
        .map(|&x| predicted.encode(&[x]).unwrap())
        .collect();
    let bound = (b[0].clone() * &b[1]).mul_output(&b[2]);
    assert!(bound.fault().is_none());
    let again = bound * &b[0];
    assert!(
        again
            .fault()
            .is_some_and(|f| f.to_string().contains("degree 3"))
    );
    let mut enc = s.enc.lock().unwrap();
    let c: Vec<Cipher> = [0.5, -0.25, 0.75]
        .iter()
        .map(|&x| enc.encode(&[x]).unwrap())
        .collect();
    let out = (c[0].clone() * &c[1]).mul_output(&c[2]);
    let got = enc.decode(&out).unwrap()[0];
    assert!((got - 0.5 * -0.25 * 0.75).abs() < 1e-6, "{got}");
    let again = out * &c[0];
    assert!(
        again
            .fault()
            .is_some_and(|f| f.to_string().contains("degree 3"))
    );
}
