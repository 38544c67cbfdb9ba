//! A few checks at the real (128-bit) paper parameters, N = 2^14.
mod ckks_support;
use ckks_support::*;
use flatcrypt::ckks::*;

#[test]
fn paper_parameters_round_trip_multiply_and_rotate() {
    let mut k = Kit::new(Params::paper(), &[1]);
    let n = k.params.slots();
    let (a, b) = (values(n, 1), values(n, 2));
    let (ca, cb) = (k.encrypt(&a), k.encrypt(&b));
    assert!(precision_bits(&k.decrypt(&ca), &a) > 25.0);
    let ab = k.ev.mul_relin_rescale(&ca, &cb).unwrap();
    let want: Vec<f64> = (0..n).map(|i| a[i] * b[i]).collect();
    let bits_ab = precision_bits(&k.decrypt(&ab), &want);
    assert!(bits_ab > 24.0, "{bits_ab}");
    let r = k.ev.rotate(&ca, 1).unwrap();
    let want: Vec<f64> = (0..n).map(|i| a[(i + 1) % n]).collect();
    assert!(precision_bits(&k.decrypt(&r), &want) > 22.0);
    let abc = k.ev.mul_relin_rescale(&ab, &ca).unwrap();
    assert_eq!(abc.level(), 0);
    let want: Vec<f64> = (0..n).map(|i| a[i] * a[i] * b[i]).collect();
    let bits_abc = precision_bits(&k.decrypt(&abc), &want);
    assert!(bits_abc > 22.0, "{bits_abc}");
    eprintln!("precision after a·b: {bits_ab:.2} bits, after a·b·a: {bits_abc:.2} bits");
}

#[test]
fn secret_key_bytes_round_trip() {
    let params = Params::paper();
    let mut kg = KeyGenerator::from_seed_insecure(&params, [5; 32]);
    let sk = kg.secret_key();
    let bytes = sk.export_insecure_bytes();
    let back = SecretKey::from_insecure_bytes(&params, &bytes).unwrap();
    assert_eq!(back.export_insecure_bytes(), bytes);
    assert!(SecretKey::from_insecure_bytes(&params, &bytes[1..]).is_err());
    assert!(SecretKey::from_insecure_bytes(&Params::insecure_test(), &bytes).is_err());
}
