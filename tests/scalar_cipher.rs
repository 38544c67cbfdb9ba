//! Ciphertexts against the noise-bound tracker on random polynomial
//! circuits: the decrypted result lies within the `Bound` prediction of the
//! f64 result, and `Bound` reports exactly the level the ciphertext has left.
//! A circuit the bound predicts to fail must fail on ciphertexts too.
//! Parameters are the small INSECURE test preset (speed) and the paper's
//! N = 2^14, Δ = 2^40 (64 cases).

mod common;

use common::circuit::{Circuit, circuit, inputs};
use flatcrypt::ckks::Params;
use flatcrypt::scalar::{
    Bound, Cipher, Decryption, Domain, Encrypted, FreshEncryption, NoiseModel, Predicted, Scalar,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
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
/// bound) for one circuit, or None when the bound predicts a failure (for
/// the statistics of `the_prediction_is_not_wildly_pessimistic`, which only
/// compares successes).
fn run(s: &Setup, c: &Circuit, xs: &[f64]) -> Option<(f64, f64, usize, usize)> {
    let clear: Vec<f64> = xs.to_vec();
    let expected = c.eval(&clear);
    let mut predicted = s.predicted.clone();
    let bounds: Vec<Bound> = xs
        .iter()
        .map(|&x| predicted.encode(&[x]).unwrap())
        .collect();
    let bound = c.eval(&bounds);
    if bound.fault().is_some() {
        return None;
    }
    let mut enc = s.enc.lock().unwrap();
    let cts: Vec<Cipher> = xs.iter().map(|&x| enc.encode(&[x]).unwrap()).collect();
    let result = c.eval(&cts);
    let got = enc.decode(&result).ok()?;
    Some((
        (got[0] - expected).abs(),
        bound.error().ok()?,
        result.level()?,
        bound.level().ok()?,
    ))
}

/// Whether a predicted fault is the worst-case magnitude check (the value
/// *may* wrap): the ciphertext may still decrypt correctly, so such a case
/// proves nothing either way.
fn may_wrap(reason: &str) -> bool {
    reason.contains("may wrap") || reason.contains("not finite")
}

/// One circuit on ciphertexts and on bounds, its result then multiplied by
/// a fresh `y` with `mul_output` (a product the cloud returns as formed)
/// when `y` is given. What the bound predicts is checked either way:
/// success — the decrypted value lies within the predicted error of the f64
/// value and the levels agree; a structural failure (no level left, a
/// degree-3 factor, scales that cannot be aligned, a scale above the
/// modulus) — the ciphertext fails too; a predicted wrap-around that does
/// not happen (the bound is a worst case) — the case is rejected, so
/// proptest counts it and generates another instead of passing silently.
fn check(s: &Setup, c: &Circuit, xs: &[f64], y: Option<f64>) -> Result<Outcome, TestCaseError> {
    let expected = c.eval(xs) * y.unwrap_or(1.0);
    let mut predicted = s.predicted.clone();
    let bounds: Vec<Bound> = xs
        .iter()
        .map(|&x| predicted.encode(&[x]).unwrap())
        .collect();
    let mut bound = c.eval(&bounds);
    if let Some(y) = y {
        bound = bound.mul_output(&predicted.encode(&[y]).unwrap());
    }
    let mut enc = s.enc.lock().unwrap();
    let cts: Vec<Cipher> = xs.iter().map(|&x| enc.encode(&[x]).unwrap()).collect();
    let mut result = c.eval(&cts);
    if let Some(y) = y {
        result = result.mul_output(&enc.encode(&[y]).unwrap());
    }
    let decoded = enc.decode(&result);
    if let Some(fault) = bound.fault() {
        if decoded.is_err() {
            return Ok(Outcome::FailedAsPredicted);
        }
        prop_assume!(
            !may_wrap(&fault.reason),
            "worst-case wrap predicted: {}",
            fault
        );
        return Err(TestCaseError::fail(format!(
            "the bound predicted a failure ({fault}) but the ciphertext decrypted"
        )));
    }
    let got = decoded.map_err(|e| {
        TestCaseError::fail(format!(
            "the bound predicted success but the ciphertext failed: {e}"
        ))
    })?;
    let (actual, predicted) = ((got[0] - expected).abs(), bound.error().unwrap());
    prop_assert!(
        actual <= predicted,
        "actual {actual:e} > predicted {predicted:e}"
    );
    prop_assert_eq!(result.level(), bound.level().ok());
    Ok(Outcome::Within)
}

/// What [`check`] found, when the case was not rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Decrypted within the predicted error, at the predicted level.
    Within,
    /// The bound predicted a failure and the ciphertext failed.
    FailedAsPredicted,
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn ciphertexts_stay_within_the_predicted_bound(c in circuit(4), xs in inputs()) {
        check(small(), &c, &xs, None)?;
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
        check(small(), &c, &xs, Some(y))?;
    }
}

/// The paper's N = 2^14, Δ = 2^40 and its depth-2 chain on 64 random
/// circuits nested three deep: most fit and stay within their bound, some
/// exhaust the chain and must fail as predicted, and a case is rejected
/// only for a worst-case wrap the ciphertext does not show. Counting the
/// outcomes makes sure both branches run and nothing is skipped unseen.
#[test]
fn at_the_papers_parameters_too() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = (circuit(3), inputs());
    let (mut within, mut failed, mut rejected) = (0, 0, 0);
    while within + failed < 64 {
        let (c, xs) = strategy.new_tree(&mut runner).unwrap().current();
        match check(paper(), &c, &xs, None) {
            Ok(Outcome::Within) => within += 1,
            Ok(Outcome::FailedAsPredicted) => failed += 1,
            Err(TestCaseError::Reject(_)) => rejected += 1,
            Err(e) => panic!("{e} for {c:?} on {xs:?}"),
        }
    }
    println!(
        "paper parameters: {within} within the bound, {failed} failed as predicted, {rejected} rejected"
    );
    assert!(within >= 32, "only {within} of 64 circuits ran to the end");
    assert!(rejected <= 8, "{rejected} worst-case rejections");
}

/// At the paper's parameters a product of four inputs needs three levels of
/// a two-level chain: the bound and the ciphertext both refuse it, and the
/// product of three fits and stays within its bound.
#[test]
fn the_papers_chain_runs_out_where_the_bound_says() {
    let x = |i| Box::new(Circuit::Input(i));
    let three = Circuit::Mul(Box::new(Circuit::Mul(x(0), x(1))), x(2));
    let four = Circuit::Mul(
        Box::new(Circuit::Mul(x(0), x(1))),
        Box::new(Circuit::Mul(x(2), Box::new(Circuit::Mul(x(0), x(1))))),
    );
    let xs = [0.9, -0.7, 0.5];
    check(paper(), &three, &xs, None).unwrap();
    let s = paper();
    let mut predicted = s.predicted.clone();
    let b: Vec<Bound> = xs
        .iter()
        .map(|&v| predicted.encode(&[v]).unwrap())
        .collect();
    assert!(three.eval(&b).fault().is_none());
    let fault = four.eval(&b).fault().expect("the bound predicts a failure");
    let mut enc = s.enc.lock().unwrap();
    let cts: Vec<Cipher> = xs.iter().map(|&v| enc.encode(&[v]).unwrap()).collect();
    let result = four.eval(&cts);
    assert!(
        enc.decode(&result).is_err(),
        "predicted {fault}, but the ciphertext decrypted"
    );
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
