//! Every SIMD kernel class this CPU has computes the same ciphertexts, bit
//! for bit, as the portable class (the oracle): key generation, public-key
//! and seeded encryption (ChaCha, samplers, NTTs), products with
//! relinearization and rescale (inner products, basis conversion),
//! rotations and conjugation (automorphisms), decryption (plain and
//! flooded), the trimmed wire forms. Parameters, keys
//! and operations are all built inside each class's scope, so the NTT plans
//! are that class's too. The bytes compared are the wire encodings. The
//! oracle runs on one thread ([`par::sequential`]), the classes on the
//! worker pool, so the pool's results are checked bit for bit as well.
mod ckks_support;
use ckks_support::*;
use flatcrypt::ckks::*;
use flatcrypt::math::par;
use flatcrypt::math::simd_class::SimdClass;
use proptest::prelude::*;

/// A 60-bit base, 40-bit scaling primes and a 60-bit special prime (the
/// shape of the benchmarks), at a size with outer NTT passes; and the
/// 55/40-bit test preset with two digits.
fn literals() -> Vec<ParamsLiteral> {
    let shape = |log_n, moduli: Vec<u32>, special: Vec<u32>, dnum| ParamsLiteral {
        log_n,
        moduli: ModuliSpec::Bits(moduli),
        special: ModuliSpec::Bits(special),
        log_scale: 40,
        secret: SecretDistribution::UniformTernary,
        security: SecurityLevel::Insecure,
        dnum,
    };
    vec![
        shape(12, vec![60, 40, 40], vec![60], None),
        shape(11, vec![55, 40, 40, 40], vec![55, 55], Some(2)),
    ]
}

/// The wire bytes of everything one pass of operations produces, and the
/// decrypted slots.
fn transcript(lit: &ParamsLiteral, s1: u64, s2: u64) -> (Vec<Vec<u8>>, Vec<Vec<f64>>) {
    let params = Params::new(lit.clone()).unwrap();
    let mut k = Kit::new(params, &[1, -3]);
    let n = k.params.slots();
    let (a, b) = (values(n, s1), values(n, s2));
    let (ca, cb) = (k.encrypt(&a), k.encrypt(&b));
    let pt = k
        .enc
        .encode(&b, k.params.max_level(), k.params.default_scale())
        .unwrap();
    let seeded = k.ske.encrypt_seeded(&pt).unwrap();
    let ev = &k.ev;
    let prod = ev.mul_relin_rescale(&ca, &cb).unwrap();
    let cts = [
        ca.clone(),
        cb.clone(),
        prod.clone(),
        ev.mul_relin_rescale(&prod, &ca).unwrap(),
        ev.rotate(&ca, 1).unwrap(),
        ev.rotate(&prod, -3).unwrap(),
        ev.conjugate(&cb).unwrap(),
        ev.mul_const(&ca, 0.7).unwrap(),
        ev.dot(&[&ca, &cb], &[&cb, &ca]).unwrap(),
    ];
    let mut bytes: Vec<Vec<u8>> = cts.iter().map(|c| c.to_bytes(&k.params)).collect();
    // Hoisted rotations (one decomposition shared by both steps) are the
    // one-by-one rotations in every class.
    for ct in [&ca, &prod] {
        let many = ev.rotate_many(ct, &[1, -3]).unwrap();
        for (r, step) in many.iter().zip([1, -3]) {
            assert_eq!(
                r,
                &ev.rotate(ct, step).unwrap(),
                "hoisted rotation by {step}"
            );
        }
        bytes.extend(many.iter().map(|c| c.to_bytes(&k.params)));
    }
    // The trimmed wire forms, written and read on the pool by ranges of
    // coefficients and by parts (the top level is the wide integer path).
    for ct in [&ca, &prod] {
        let trim = Trim {
            c0_bits: 9,
            c1_bits: 17,
        };
        let wire = ct.to_trimmed_bytes(&k.params, trim).unwrap();
        let (back, got) = Ciphertext::from_trimmed_bytes(&k.params, &wire).unwrap();
        assert_eq!(got, trim);
        bytes.push(back.to_bytes(&k.params));
        bytes.push(wire);
    }
    let wire = seeded.to_trimmed_bytes(&k.params, 11).unwrap();
    let (back, _) = SeededCiphertext::from_trimmed_bytes(&k.params, &wire).unwrap();
    bytes.push(back.to_bytes(&k.params));
    bytes.push(wire);
    bytes.push(seeded.to_bytes(&k.params));
    bytes.push(k.pke.encrypt(&pt).unwrap().to_bytes(&k.params));
    // Encryption straight from values (the error drawn while encoding).
    let direct = k
        .ske
        .encrypt_values_seeded(&k.enc, &a, k.params.max_level(), k.params.default_scale())
        .unwrap();
    bytes.push(direct.to_bytes(&k.params));
    let mut slots: Vec<Vec<f64>> = cts.iter().map(|c| k.decrypt(c)).collect();
    // Flooded decryptions (the noise drawn while decrypting), two in a row
    // so that the sampler's state after the first counts too.
    let flooding = Flooding {
        max_slot_std: f64::INFINITY,
        ..Flooding::default()
    };
    for c in [&ca, &prod] {
        slots.push(k.dec.decrypt_flooded(c, 1e-9, &flooding).unwrap());
    }
    (bytes, slots)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3))]

    #[test]
    fn every_class_matches_the_portable_one_bit_for_bit(s1 in any::<u64>(), s2 in any::<u64>()) {
        for lit in literals() {
            let oracle = SimdClass::Portable
                .scope(|| par::sequential(|| transcript(&lit, s1, s2)))
                .unwrap();
            for class in SimdClass::supported() {
                let got = class.scope(|| transcript(&lit, s1, s2)).unwrap();
                for (i, (g, o)) in got.0.iter().zip(&oracle.0).enumerate() {
                    prop_assert!(g == o, "{class}: object {i} differs from the portable class on one thread");
                }
                for (g, o) in got.1.iter().zip(&oracle.1) {
                    prop_assert!(g.iter().zip(o).all(|(x, y)| x.to_bits() == y.to_bits()), "{class}: decryption differs");
                }
            }
        }
    }
}

#[test]
fn the_pool_has_every_core() {
    assert_eq!(par::threads(), par::cores());
    assert_eq!(par::sequential(par::threads), 1);
}

#[test]
fn a_class_the_cpu_lacks_is_refused() {
    for class in SimdClass::ALL {
        let r = class.scope(SimdClass::active);
        if class.is_supported() {
            assert_eq!(r, Ok(class));
        } else {
            assert!(matches!(
                r,
                Err(flatcrypt::math::simd_class::SimdError::Unsupported { .. })
            ));
        }
    }
}
