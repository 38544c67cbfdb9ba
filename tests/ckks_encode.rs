//! Encoding precision and limits.
use flatcrypt::ckks::*;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]
    #[test]
    fn encode_decode_keeps_about_35_bits(v in prop::collection::vec(-100.0f64..100.0, 1..64), level in 0usize..4) {
        let params = Params::insecure_test();
        let enc = Encoder::new(&params);
        let pt = enc.encode(&v, level, params.default_scale()).unwrap();
        let got = enc.decode(&pt).unwrap();
        let err = v.iter().zip(&got).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(err < 2f64.powi(-32), "{err}");
        prop_assert!(got[v.len()..].iter().all(|x| x.abs() < 2f64.powi(-32)));
    }

    #[test]
    fn constants_fill_every_slot(c in -1000.0f64..1000.0) {
        let params = Params::insecure_test();
        let enc = Encoder::new(&params);
        let got = enc.decode(&enc.encode_constant(c, 1, params.default_scale()).unwrap()).unwrap();
        prop_assert!(got.iter().all(|x| (x - c).abs() < 2f64.powi(-38)));
    }
}

#[test]
fn limits_are_enforced() {
    let params = Params::insecure_test();
    let enc = Encoder::new(&params);
    let s = params.default_scale();
    let limit = enc.max_value(0, s);
    assert!(enc.encode(&[limit * 0.99], 0, s).is_ok());
    assert!(matches!(
        enc.encode(&[limit], 0, s),
        Err(CkksError::ValueTooLarge { .. })
    ));
    assert!(matches!(
        enc.encode(&[f64::INFINITY], 0, s),
        Err(CkksError::NonFinite { .. })
    ));
    assert!(matches!(
        enc.encode(&vec![0.0; params.slots() + 1], 0, s),
        Err(CkksError::TooManyValues { .. })
    ));
    assert!(matches!(
        enc.encode(&[1.0], 9, s),
        Err(CkksError::NoSuchLevel { .. })
    ));
}
