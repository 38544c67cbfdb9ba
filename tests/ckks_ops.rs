//! Every homomorphic operation against f64 on random vectors, at the small
//! INSECURE test parameters (N = 2^11, Δ = 2^40), asserting a minimum
//! precision in bits (−log2 of the largest slot error, values in [−1, 1]).
mod ckks_support;
use ckks_support::*;
use flatcrypt::ckks::*;
use proptest::prelude::*;
use std::sync::Mutex;
use std::sync::OnceLock;

fn kit() -> &'static Mutex<Kit> {
    static KIT: OnceLock<Mutex<Kit>> = OnceLock::new();
    KIT.get_or_init(|| Mutex::new(Kit::new(Params::insecure_test(), &[1, 5, -3])))
}

fn zip(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| f(*x, *y)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn linear_ops_match_f64(s1 in any::<u64>(), s2 in any::<u64>(), c in -4.0f64..4.0) {
        let mut k = kit().lock().unwrap();
        let n = k.params.slots();
        let (a, b) = (values(n, s1), values(n, s2));
        let (ca, cb) = (k.encrypt(&a), k.encrypt(&b));
        let ev = &k.ev;
        prop_assert!(precision_bits(&k.decrypt(&ev.add(&ca, &cb).unwrap()), &zip(&a, &b, |x, y| x + y)) > 27.0);
        prop_assert!(precision_bits(&k.decrypt(&ev.sub(&ca, &cb).unwrap()), &zip(&a, &b, |x, y| x - y)) > 27.0);
        prop_assert!(precision_bits(&k.decrypt(&ev.neg(&ca).unwrap()), &zip(&a, &b, |x, _| -x)) > 28.0);
        prop_assert!(precision_bits(&k.decrypt(&ev.add_const(&ca, c).unwrap()), &zip(&a, &b, |x, _| x + c)) > 28.0);
        let m = ev.mul_const(&ca, c).unwrap();
        prop_assert_eq!(m.level(), ca.level() - 1);
        let q_top = k.params.q()[ca.level()] as f64;
        prop_assert_eq!(m.scale(), ca.scale() * ca.scale() / q_top);
        prop_assert!(precision_bits(&k.decrypt(&m), &zip(&a, &b, |x, _| x * c)) > 26.0);
        let m3 = ev.mul_const(&ca, -3.0).unwrap();
        prop_assert_eq!(m3.level(), ca.level());
        prop_assert!(precision_bits(&k.decrypt(&m3), &zip(&a, &b, |x, _| -3.0 * x)) > 26.0);
        let pb = k.enc.encode(&b, ca.level(), ca.scale()).unwrap();
        prop_assert!(precision_bits(&k.decrypt(&ev.add_plain(&ca, &pb).unwrap()), &zip(&a, &b, |x, y| x + y)) > 27.0);
        let mp = ev.rescale(&ev.mul_plain(&ca, &pb).unwrap()).unwrap();
        prop_assert!(precision_bits(&k.decrypt(&mp), &zip(&a, &b, |x, y| x * y)) > 26.0);
    }

    #[test]
    fn multiply_chain_of_depth_two_stays_within_its_bound(s1 in any::<u64>(), s2 in any::<u64>(), s3 in any::<u64>()) {
        let mut k = kit().lock().unwrap();
        let n = k.params.slots();
        let (a, b, c) = (values(n, s1), values(n, s2), values(n, s3));
        let (ca, cb, cc) = (k.encrypt(&a), k.encrypt(&b), k.encrypt(&c));
        let ab = k.ev.mul_relin_rescale(&ca, &cb).unwrap();
        let q = k.params.q()[ca.level()] as f64;
        prop_assert_eq!(ab.scale(), ca.scale() * cb.scale() / q);
        let abc = k.ev.mul_relin_rescale(&ab, &cc).unwrap();
        prop_assert_eq!(abc.level(), ca.level() - 2);
        let want: Vec<f64> = (0..n).map(|i| a[i] * b[i] * c[i]).collect();
        let bits = precision_bits(&k.decrypt(&abc), &want);
        // Lemma 1 with the worst-case constants of these parameters
        // (public-key encryption, |values| ≤ 1): each product adds
        // ν_x ε_y + ν_y ε_x + ε_x ε_y, its relinearization's key switch at
        // the product's scale and its rescale's rounding at the new scale.
        let m = flatcrypt::scalar::NoiseModel::from_params(
            &k.params,
            flatcrypt::scalar::FreshEncryption::PublicKey,
        )
        .unwrap();
        let (eps, top) = (m.fresh_error(), ca.level());
        let step = |eps_x: f64, nu_x: f64, sx: f64, sy: f64, level: usize| {
            let product = nu_x * eps + eps_x + eps_x * eps;
            let after = sx * sy / k.params.q()[level] as f64;
            product + m.relinearize_noise(level) / (sx * sy) + m.rescale_noise() / after
        };
        let eps_ab = step(eps, 1.0, ca.scale(), cb.scale(), top);
        let eps_abc = step(eps_ab, 1.0 + eps_ab, ab.scale(), cc.scale(), top - 1);
        prop_assert!(bits >= -eps_abc.log2(), "{bits} bits, bound {:.2} bits", -eps_abc.log2());
        eprintln!("depth-2 multiply chain: {bits:.2} bits (bound {:.2})", -eps_abc.log2());
        // dot = one relinearization and one rescale for the whole sum.
        let d = k.ev.dot(&[&ca, &cb], &[&cb, &cc]).unwrap();
        prop_assert_eq!(d.level(), ca.level() - 1);
        let want: Vec<f64> = (0..n).map(|i| a[i] * b[i] + b[i] * c[i]).collect();
        prop_assert!(precision_bits(&k.decrypt(&d), &want) > 25.0);
        let dc = k.ev.dot_const(&[&ca, &cb], &[0.25, -1.5]).unwrap();
        let want: Vec<f64> = (0..n).map(|i| 0.25 * a[i] - 1.5 * b[i]).collect();
        prop_assert!(precision_bits(&k.decrypt(&dc), &want) > 25.0);
    }

    #[test]
    fn rotations_and_conjugation(s1 in any::<u64>()) {
        let mut k = kit().lock().unwrap();
        let n = k.params.slots();
        let a = values(n, s1);
        let ca = k.encrypt(&a);
        for step in [1i64, 5, -3] {
            let r = k.ev.rotate(&ca, step).unwrap();
            let want: Vec<f64> = (0..n).map(|i| a[(i as i64 + step).rem_euclid(n as i64) as usize]).collect();
            prop_assert!(precision_bits(&k.decrypt(&r), &want) > 25.0, "step {step}");
        }
        prop_assert!(precision_bits(&k.decrypt(&k.ev.conjugate(&ca).unwrap()), &a) > 25.0);
        prop_assert_eq!(k.ev.rotate(&ca, 2).unwrap_err(), CkksError::MissingGaloisKey { step: 2 });
        prop_assert!(precision_bits(&k.decrypt(&k.ev.rotate(&ca, n as i64).unwrap()), &a) > 28.0);
    }

    #[test]
    fn hoisted_rotations_equal_one_by_one_bit_for_bit(s1 in any::<u64>(), s2 in any::<u64>()) {
        let mut k = kit().lock().unwrap();
        let n = k.params.slots() as i64;
        let (ca, cb) = (k.encrypt(&values(n as usize, s1)), k.encrypt(&values(n as usize, s2)));
        let low = k.ev.mul_relin_rescale(&ca, &cb).unwrap(); // a lower level, another scale
        let steps = [1i64, 5, -3, 0, n, 1 - n];
        for ct in [&ca, &low] {
            let many = k.ev.rotate_many(ct, &steps).unwrap();
            prop_assert_eq!(many.len(), steps.len());
            for (r, &step) in many.iter().zip(&steps) {
                prop_assert_eq!(r, &k.ev.rotate(ct, step).unwrap(), "step {}", step);
            }
        }
        prop_assert!(k.ev.rotate_many(&ca, &[]).unwrap().is_empty());
        prop_assert_eq!(k.ev.rotate_many(&ca, &[1, 2, 4]).unwrap_err(), CkksError::MissingGaloisKey { step: 2 });
        let t = k.ev.tensor(&ca, &cb).unwrap();
        prop_assert_eq!(k.ev.rotate_many(&t, &[1]).unwrap_err(), CkksError::Degree { op: "rotate", degree: 2 });
    }

    #[test]
    fn addition_across_levels_aligns_scales_exactly(s1 in any::<u64>(), s2 in any::<u64>()) {
        let mut k = kit().lock().unwrap();
        let n = k.params.slots();
        let (a, b) = (values(n, s1), values(n, s2));
        let (ca, cb) = (k.encrypt(&a), k.encrypt(&b));
        let ab = k.ev.mul_relin_rescale(&ca, &cb).unwrap(); // level L−1, scale Δ²/q_L ≠ Δ
        prop_assert!(!same_scale(ab.scale(), ca.scale()));
        for (x, y) in [(&ab, &ca), (&ca, &ab)] {
            let s = k.ev.add(x, y).unwrap();
            prop_assert_eq!(s.level(), ab.level()); // the fresh operand is aligned by one rescale
            let want: Vec<f64> = (0..n).map(|i| a[i] * b[i] + a[i]).collect();
            prop_assert!(precision_bits(&k.decrypt(&s), &want) > 25.0);
        }
        // Same level, different scales: costs one level.
        let a1 = k.ev.drop_level(&ca, ab.level()).unwrap();
        let s = k.ev.add(&a1, &ab).unwrap();
        prop_assert_eq!(s.level(), ab.level() - 1);
        let want: Vec<f64> = (0..n).map(|i| a[i] * b[i] + a[i]).collect();
        prop_assert!(precision_bits(&k.decrypt(&s), &want) > 25.0);
    }
}

#[test]
fn seeded_and_full_symmetric_encryption_agree() {
    let mut k = kit().lock().unwrap();
    let n = k.params.slots();
    let a = values(n, 77);
    let pt = k
        .enc
        .encode(&a, k.params.max_level(), k.params.default_scale())
        .unwrap();
    let seeded = k.ske.encrypt_seeded(&pt).unwrap();
    let level = seeded.level();
    let full = seeded.expand(&k.params).unwrap();
    assert_eq!(full.level(), level);
    assert!(precision_bits(&k.decrypt(&full), &a) > 30.0);
    let other = k.ske.encrypt(&pt).unwrap();
    assert_ne!(other, full); // fresh seed and noise every time
    assert!(precision_bits(&k.decrypt(&other), &a) > 30.0);
    // Encoding and encrypting in one pass (error added before the NTT)
    // decrypts as well, and refuses what encoding refuses.
    let (l, s) = (k.params.max_level(), k.params.default_scale());
    let enc = k.enc.clone();
    let fused = k.ske.encrypt_values_seeded(&enc, &a, l, s).unwrap();
    assert_eq!((fused.level(), fused.scale()), (l, s));
    let fused = fused.expand(&k.params).unwrap();
    assert!(precision_bits(&k.decrypt(&fused), &a) > 30.0);
    assert!(matches!(
        k.ske.encrypt_values_seeded(&enc, &[f64::NAN], l, s),
        Err(CkksError::NonFinite { index: 0 })
    ));
    assert!(matches!(
        k.ske.encrypt_values_seeded(&enc, &[1e30], l, s),
        Err(CkksError::ValueTooLarge { .. })
    ));
}

#[test]
fn errors_are_structured() {
    let mut k = kit().lock().unwrap();
    let a = vec![0.5; 8];
    let mut c = k.encrypt(&a);
    for _ in 0..k.params.max_level() {
        c = k.ev.mul_const(&c, 0.5).unwrap();
    }
    assert_eq!(c.level(), 0);
    assert_eq!(
        k.ev.rescale(&c).unwrap_err(),
        CkksError::LevelExhausted {
            op: "rescale",
            level: 0
        }
    );
    assert!(matches!(
        k.ev.mul_relin_rescale(&c, &c),
        Err(CkksError::LevelExhausted { .. })
    ));
    let other = Params::new(ParamsLiteral {
        log_scale: 39,
        ..k.params.literal().clone()
    })
    .unwrap();
    let foreign = Kit::new(other, &[]).encrypt(&a);
    assert!(matches!(
        k.ev.add(&c, &foreign),
        Err(CkksError::ParamsMismatch { .. })
    ));
    assert!(matches!(
        k.enc.encode(&[f64::NAN], 0, 2f64.powi(40)),
        Err(CkksError::NonFinite { index: 0 })
    ));
    assert!(matches!(
        k.enc.encode(&[1e6], 0, 2f64.powi(40)),
        Err(CkksError::ValueTooLarge { .. })
    ));
    assert!(matches!(
        k.enc.encode(&[1.0], 0, 2f64.powi(60)),
        Err(CkksError::ScaleOutOfRange { .. })
    ));
}

#[test]
fn flooded_decryptions_have_the_standard_deviation_of_the_formula() {
    let mut k = kit().lock().unwrap();
    let (n, slots) = (k.params.n(), k.params.slots());
    let c = k.encrypt(&values(slots, 5));
    let exact = k.dec.decrypt_decode(&c).unwrap();
    let flooding = Flooding::default();
    let noise = 2f64.powi(-45);
    let mut sum_sq = 0.0;
    let repeats = 16;
    for _ in 0..repeats {
        let got = k.dec.decrypt_flooded(&c, noise, &flooding).unwrap();
        sum_sq += got
            .iter()
            .zip(&exact)
            .map(|(g, e)| (g - e).powi(2))
            .sum::<f64>();
    }
    let std = (sum_sq / (repeats * slots) as f64).sqrt();
    // √(12·τ)·2^15·B·√(N/2), the formula spelled out (τ = 2^14 by default).
    let tau = 16384f64;
    assert_eq!(flooding.budget, tau as u64);
    let formula = (12.0 * tau).sqrt() * 2f64.powi(15) * noise * (n as f64 / 2.0).sqrt();
    assert_eq!(flooding.slot_std(n, noise), formula);
    assert!((std / formula - 1.0).abs() < 0.2, "{std:e} vs {formula:e}");
}

#[test]
fn flooding_that_overflows_or_swamps_the_value_is_refused() {
    let mut k = kit().lock().unwrap();
    let slots = k.params.slots();
    let c = k.encrypt(&values(slots, 6));
    let huge_bits = Flooding {
        stat_bits: 3000,
        ..Flooding::default()
    };
    let refused = |r: Result<Vec<f64>, CkksError>| matches!(r, Err(CkksError::Flooding { .. }));
    assert!(refused(k.dec.decrypt_flooded(
        &c,
        2f64.powi(-45),
        &huge_bits
    )));
    for noise in [1e300, f64::NAN, f64::INFINITY, 0.0, -1.0, 1e-6] {
        assert!(
            refused(k.dec.decrypt_flooded(&c, noise, &Flooding::default())),
            "{noise}"
        );
    }
    let no_budget = Flooding {
        budget: 0,
        ..Flooding::default()
    };
    assert!(refused(k.dec.decrypt_flooded(
        &c,
        2f64.powi(-45),
        &no_budget
    )));
}

#[test]
fn a_product_headed_for_decryption_drops_the_limbs_it_does_not_need() {
    let mut k = kit().lock().unwrap();
    let n = k.params.slots();
    let a = values(n, 5);
    let ca = k.encrypt(&a);
    // A pending product at Δ² = 2^80 on 55 + 3·40 bits: 2^80 · 2^8 fits
    // q_0 q_1 (95 bits), so levels 2 and 3 can go.
    let t = k.ev.tensor(&ca, &ca).unwrap();
    let dropped = k.ev.drop_to_fit(&t, 8.0).unwrap();
    assert_eq!((t.level(), dropped.level()), (3, 1));
    assert_eq!((dropped.degree(), dropped.scale()), (2, t.scale()));
    let want: Vec<f64> = a.iter().map(|x| x * x).collect();
    assert!(precision_bits(&k.decrypt(&dropped), &want) > 25.0);
    // A magnitude the chain cannot hold keeps every limb.
    assert_eq!(k.ev.drop_to_fit(&t, 300.0).unwrap().level(), 3);
}

/// The alignment rules of lazy products, on real ciphertexts: a value and a
/// product meet by an exact lift (no level), a product above a value comes
/// down to the value's level first, a difference negates the parts only the
/// product has, in-place and out-of-place additions agree, and `settle`
/// relinearizes (and rescales only a product's scale).
#[test]
fn products_and_values_align_without_spending_levels() {
    let mut k = kit().lock().unwrap();
    let n = k.params.slots();
    let (a, b) = (values(n, 11), values(n, 12));
    let (ca, cb) = (k.encrypt(&a), k.encrypt(&b));
    let top = ca.level();
    let ab = k.ev.tensor(&ca, &cb).unwrap();
    let want = |f: &dyn Fn(f64, f64) -> f64| -> Vec<f64> {
        a.iter().zip(&b).map(|(&x, &y)| f(x, y)).collect()
    };

    // Same level: the fresh value is lifted to Δ², nothing is rescaled.
    let sum = k.ev.add(&ca, &ab).unwrap();
    assert_eq!((sum.level(), sum.degree()), (top, 2));
    assert!(precision_bits(&k.decrypt(&sum), &want(&|x, y| x + x * y)) > 25.0);
    let diff = k.ev.sub(&ca, &ab).unwrap();
    assert!(precision_bits(&k.decrypt(&diff), &want(&|x, y| x - x * y)) > 25.0);
    let mut in_place = ca.clone();
    k.ev.add_assign(&mut in_place, &ab).unwrap();
    assert_eq!(in_place, sum);

    // A product at the top level and a settled value one level down: the
    // product comes down to that level (at the square of its scale).
    let settled = k.ev.settle(&ab).unwrap();
    assert_eq!((settled.level(), settled.degree()), (top - 1, 1));
    let mixed = k.ev.add(&ab, &settled).unwrap();
    assert_eq!((mixed.level(), mixed.degree()), (top - 1, 2));
    assert!(precision_bits(&k.decrypt(&mixed), &want(&|x, y| 2.0 * x * y)) > 24.0);

    // A tensor rescaled but not relinearized would be relinearized at
    // scale ≈ Δ, where the key-switch noise weighs 2^40 times more than in
    // the fused step at Δ². The relinearization key's digits are sized for
    // Δ² (up to P·Δ·2^-10), so this is refused rather than computed with
    // most of the precision gone; settling before the rescale is what works.
    let rescaled = k.ev.rescale(&ab).unwrap();
    assert_eq!(rescaled.degree(), 2);
    assert!(!k.ev.is_product_scale(rescaled.scale()));
    assert!(k.params.relin_digits_exceed_special());
    assert!(matches!(
        k.ev.settle(&rescaled),
        Err(CkksError::RelinearizeAfterRescale { .. })
    ));
    assert!(matches!(
        k.ev.relinearize(&rescaled),
        Err(CkksError::RelinearizeAfterRescale { .. })
    ));
    assert!(precision_bits(&k.decrypt(&settled), &want(&|x, y| x * y)) > 25.0);
    // `Bound` refuses the same (it asks the model the same question); with
    // Δ = 2^30 the relinearization key keeps fine digits and nobody refuses.
    let fine = Params::new(ParamsLiteral {
        log_n: 11,
        moduli: ModuliSpec::Bits(vec![55, 30, 30]),
        special: ModuliSpec::Bits(vec![55]),
        log_scale: 30,
        secret: SecretDistribution::UniformTernary,
        security: SecurityLevel::Insecure,
        dnum: None,
    })
    .unwrap();
    for (params, coarse) in [
        (k.params.clone(), true),
        (Params::paper(), true),
        (fine, false),
    ] {
        let model = flatcrypt::scalar::NoiseModel::from_params(
            &params,
            flatcrypt::scalar::FreshEncryption::PublicKey,
        )
        .unwrap();
        assert_eq!(params.relin_digits_exceed_special(), coarse);
        assert_eq!(model.relin_needs_product_scale(), coarse);
    }
}

/// A relinearization done straight into the trimmed wire form writes the
/// bytes of the relinearized ciphertext's own trimmed form — with one
/// special prime (its ModDown lifts the one residue) and with two (a basis
/// conversion), at the top level and one below.
#[test]
fn relinearizing_into_the_trimmed_form_writes_the_same_bytes() {
    let two_special = Params::new(ParamsLiteral {
        log_n: 11,
        moduli: ModuliSpec::Bits(vec![55, 30, 30]),
        special: ModuliSpec::Bits(vec![45, 45]),
        log_scale: 30,
        secret: SecretDistribution::UniformTernary,
        security: SecurityLevel::Insecure,
        dnum: None,
    })
    .unwrap();
    let loop_chain = Params::new(ParamsLiteral::for_pending(14, 1, 56, 7.0)).unwrap();
    for params in [Params::insecure_test(), two_special, loop_chain] {
        let mut k = Kit::new(params, &[]);
        let n = k.params.slots();
        let (a, b) = (k.encrypt(&values(n, 1)), k.encrypt(&values(n, 2)));
        let top = k.ev.tensor(&a, &b).unwrap();
        // (The loop's chain cannot hold a product one level down.)
        let below = k.ev.drop_level(&a, k.params.max_level() - 1).unwrap();
        let below = k.ev.tensor(&below, &below).ok();
        for t in std::iter::once(top).chain(below) {
            for trim in [
                Trim::NONE,
                Trim {
                    c0_bits: 9,
                    c1_bits: 4,
                },
            ] {
                let eager = k.ev.relinearize(&t).unwrap();
                assert_eq!(
                    k.ev.relinearize_trimmed(&t, trim).unwrap(),
                    eager.to_trimmed_bytes(&k.params, trim).unwrap(),
                    "level {}, {trim:?}",
                    t.level()
                );
                // A relinearized ciphertext is written as it is.
                assert_eq!(
                    k.ev.relinearize_trimmed(&eager, trim).unwrap(),
                    eager.to_trimmed_bytes(&k.params, trim).unwrap()
                );
            }
        }
    }
}
