//! `Scalar` in the ecosystem's terms: nalgebra's `Matrix2<S> * Vector2<S>`
//! runs on every scalar and matches f64 within the predicted bound; num-traits'
//! `Zero`/`One`, `Sum`, the assignment operators and constants on the left
//! behave as numbers, and a ciphertext never answers a question it cannot
//! (the constant 0 is known to be zero, an encryption of 0 is not).

use flatcrypt::ckks::Params;
use flatcrypt::scalar::num_traits::{One, Zero};
use flatcrypt::scalar::{
    Bound, Cipher, Clear, Domain, Encrypted, Fixed, FreshEncryption, NoiseModel, Predicted,
    Quantized, Scalar,
};
use nalgebra::{Matrix2, Vector2};

const M: [[f64; 2]; 2] = [[0.7, -1.3], [0.25, 2.0]];
const X: [f64; 2] = [0.4, -0.9];

/// M·x by nalgebra, then 2·y₀ − y₁ + Σ y and y₀ += y₁ by the operators.
fn circuit<D: Domain>(d: &mut D) -> Vec<D::Value> {
    let mut e = |x: f64| d.encode(&[x]).unwrap();
    let m = Matrix2::new(e(M[0][0]), e(M[0][1]), e(M[1][0]), e(M[1][1]));
    let x = Vector2::new(e(X[0]), e(X[1]));
    let y = m * x;
    let mut acc = D::Value::zero();
    acc += &y[0];
    acc -= y[1].clone();
    let total: D::Value = y.iter().sum();
    let combined = y[0].clone() * 2.0 - y[1].clone() + total * 0.5;
    vec![y[0].clone(), y[1].clone(), acc, combined]
}

fn exact() -> Vec<f64> {
    let y0 = M[0][0] * X[0] + M[0][1] * X[1];
    let y1 = M[1][0] * X[0] + M[1][1] * X[1];
    vec![y0, y1, y0 - y1, 2.0 * y0 - y1 + (y0 + y1) * 0.5]
}

fn decode<D: Domain>(d: &mut D, values: &[D::Value]) -> Vec<f64> {
    values.iter().map(|v| d.decode(v).unwrap()[0]).collect()
}

#[test]
fn nalgebra_products_match_f64_within_the_bound() {
    let mut clear = Clear::default();
    let c = circuit(&mut clear);
    for (got, want) in decode(&mut clear, &c).iter().zip(exact()) {
        assert!(
            (got - want).abs() <= 1e-15 * (1.0 + want.abs()),
            "{got} vs {want}"
        );
    }
    let exact = exact();

    let frac_bits = 24;
    let mut quantized = Quantized::new(frac_bits);
    let fixed = circuit(&mut quantized);
    let mut fixed_model = Predicted::new(NoiseModel::fixed_point(frac_bits).unwrap());
    let fixed_bounds: Vec<Bound> = circuit(&mut fixed_model);
    for ((got, b), want) in decode(&mut quantized, &fixed)
        .iter()
        .zip(&fixed_bounds)
        .zip(&exact)
    {
        assert!(
            (got - want).abs() <= b.error().unwrap(),
            "Fixed {got} vs {want}, bound {b:?}"
        );
    }

    let params = Params::insecure_test(); // INSECURE: speed only
    let mut encrypted = Encrypted::from_seed_insecure(&params, [3; 32], 1, &[]).unwrap();
    // Arithmetic against the worst-case bound: exact decryption (INSECURE).
    encrypted.set_decryption(flatcrypt::scalar::Decryption::UnfloodedInsecure);
    let cts: Vec<Cipher> = circuit(&mut encrypted);
    let mut predicted =
        Predicted::new(NoiseModel::from_params(&params, FreshEncryption::SecretKey).unwrap());
    let bounds: Vec<Bound> = circuit(&mut predicted);
    for ((got, b), want) in decode(&mut encrypted, &cts).iter().zip(&bounds).zip(&exact) {
        assert!(
            (b.nominal().unwrap() - want).abs() <= 1e-12,
            "Bound's nominal is the clear value"
        );
        let err = (got - want).abs();
        assert!(
            err <= b.error().unwrap(),
            "Cipher error {err:e} > bound {:e}",
            b.error().unwrap()
        );
    }
    for (ct, b) in cts.iter().zip(&bounds) {
        assert_eq!(ct.level(), Some(b.level().unwrap()), "levels agree");
    }
}

#[test]
fn constants_materialize_and_never_answer_wrongly() {
    let params = Params::insecure_test(); // INSECURE: speed only
    let mut encrypted = Encrypted::from_seed_insecure(&params, [4; 32], 1, &[]).unwrap();
    // Arithmetic against the worst-case bound: exact decryption (INSECURE).
    encrypted.set_decryption(flatcrypt::scalar::Decryption::UnfloodedInsecure);
    let zero_ct = encrypted.encode(&[0.0]).unwrap();
    assert!(Cipher::zero().is_zero());
    assert!(
        !zero_ct.is_zero(),
        "the cloud cannot know a ciphertext holds 0"
    );
    assert!(Cipher::one().is_one());
    assert!(Cipher::zero().fault().is_none());
    assert!(
        Cipher::zero().into_ciphertext().is_err(),
        "a bare constant is never sent"
    );
    assert_eq!(
        zero_ct.clone(),
        zero_ct.clone(),
        "a ciphertext equals itself"
    );
    assert_ne!(
        zero_ct,
        encrypted.encode(&[0.0]).unwrap(),
        "two encryptions differ"
    );
    // The constant 1 leaves a ciphertext as it is; 0 times it is the constant 0.
    assert_eq!(Cipher::one() * zero_ct.clone(), zero_ct);
    assert!((Cipher::zero() * zero_ct.clone()).is_zero());
    // Constants on the left decrypt like constants on the right.
    let x = encrypted.encode(&[0.3]).unwrap();
    let left = encrypted.decode(&(1.5 - 2.0 * x.clone())).unwrap()[0];
    let right = encrypted.decode(&(x * -2.0 + 1.5)).unwrap()[0];
    assert!((left - right).abs() < 1e-6 && (left - 0.9).abs() < 1e-6);
    // Sum of nothing is the constant 0; NaN constants are faults.
    assert!(std::iter::empty::<Cipher>().sum::<Cipher>().is_zero());
    assert!(Cipher::constant(f64::NAN).fault().is_some());

    // Fixed knows its words: zero and an exact 0 are both zero and equal.
    let q = Fixed::from_f64(0.0, 16);
    assert!(q.is_zero() && Fixed::zero().is_zero());
    assert_eq!(Fixed::zero(), q);
    assert_eq!(
        (Fixed::one() + Fixed::from_f64(0.25, 16)).to_f64(),
        Ok(1.25)
    );
    assert_eq!((3.0 * Fixed::from_f64(0.5, 16)).to_f64(), Ok(1.5));
    assert!(Fixed::zero().raw().is_err(), "a constant has no word yet");

    // Bound mirrors the ciphertext's constants.
    let model =
        std::sync::Arc::new(NoiseModel::from_params(&params, FreshEncryption::SecretKey).unwrap());
    let b = Bound::fresh_value(&model, 0.3);
    assert_eq!(Bound::one() * b.clone(), b);
    assert_eq!(Bound::zero().error(), Ok(0.0));
    assert!((Bound::zero() * b.clone()).is_zero());
    assert!(!b.is_zero());
    let mut f = 1.0;
    f += f64::one();
    assert_eq!(f, 2.0);
}

/// Generic code may name the ecosystem's traits through `Scalar` alone.
fn generic_sum<S: Scalar>(xs: &[S]) -> S {
    let mut acc = S::zero();
    for x in xs {
        acc += x;
    }
    acc * S::one() + xs.iter().sum::<S>()
}

#[test]
fn generic_code_uses_zero_one_sum_and_assignment() {
    assert_eq!(generic_sum(&[1.0, 2.0, 3.5]), 13.0);
    let q = [Fixed::from_f64(1.0, 8), Fixed::from_f64(0.5, 8)];
    assert_eq!(generic_sum(&q).to_f64(), Ok(3.0));
}
