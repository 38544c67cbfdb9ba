//! Wire format: round trips, validation, robustness against mutated bytes
//! (proptest + a brief in-test fuzz run with the fuzz target's oracle), and
//! sizes. All keys come from fixed seeds: INSECURE by design.

use flatcrypt::ckks::wire::fuzzing::{check_all_decoders, tiny_insecure_params};
use flatcrypt::ckks::wire::{HEADER_LEN, ObjectKind};
use flatcrypt::ckks::*;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::{Arc, OnceLock};

/// Rotation steps every fixture holds keys for (plus conjugation).
const STEPS: [i64; 3] = [1, 3, -1];

/// Keys and sample objects for one parameter set (fixed seeds: INSECURE).
struct Fixture {
    params: Params,
    sk: Arc<SecretKey>,
    pk: PublicKey,
    evk: EvaluationKeys,
    values: Vec<f64>,
    ct: Ciphertext,
    seeded: SeededCiphertext,
    pt: Plaintext,
}

impl Fixture {
    fn new(params: Params) -> Fixture {
        let mut kg = KeyGenerator::from_seed_insecure(&params, [9; 32]);
        let sk = Arc::new(kg.secret_key());
        let pk = kg.public_key(&sk).unwrap();
        let evk = EvaluationKeys {
            relin: Some(kg.relin_key(&sk).unwrap()),
            galois: kg.galois_keys(&sk, &STEPS, true).unwrap(),
        };
        let slots = params.slots();
        let values: Vec<f64> = (0..slots)
            .map(|i| ((i * 37 % 101) as f64 - 50.0) / 25.0)
            .collect();
        let pt = Encoder::new(&params)
            .encode(&values, params.max_level(), params.default_scale())
            .unwrap();
        let ct = Encryptor::from_seed_insecure(&params, &pk, [1; 32])
            .unwrap()
            .encrypt(&pt)
            .unwrap();
        let seeded = SymmetricEncryptor::from_seed_insecure(&params, sk.clone(), [2; 32])
            .unwrap()
            .encrypt_seeded(&pt)
            .unwrap();
        Fixture {
            params,
            sk,
            pk,
            evk,
            values,
            ct,
            seeded,
            pt,
        }
    }

    fn decrypt(&self, ct: &Ciphertext) -> Vec<f64> {
        Decryptor::from_seed_insecure(&self.params, self.sk.clone(), [3; 32])
            .unwrap()
            .decrypt_decode(ct)
            .unwrap()
    }
}

/// The engine's insecure test preset (N = 2^11), built once.
fn fx() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| Fixture::new(Params::insecure_test()))
}

/// The fuzz target's tiny preset (N = 16), built once.
fn tiny() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| Fixture::new(tiny_insecure_params()))
}

fn max_err(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn ciphertext_round_trip_is_exact_and_decrypts() {
    let f = fx();
    let bytes = f.ct.to_bytes(&f.params);
    assert_eq!(bytes.len(), f.ct.serialized_len(&f.params));
    let back = Ciphertext::from_bytes(&f.params, &bytes).unwrap();
    assert_eq!(back, f.ct);
    assert_eq!(f.decrypt(&back), f.decrypt(&f.ct));
    assert!(max_err(&f.decrypt(&back), &f.values) < 1e-6);
    // Lower levels and non-power-of-two scales round-trip too.
    let ev = f.evk.clone().into_evaluator(&f.params).unwrap();
    let low = ev.mul_relin_rescale(&f.ct, &f.ct).unwrap();
    let back = Ciphertext::from_bytes(&f.params, &low.to_bytes(&f.params)).unwrap();
    assert_eq!(back, low);
    assert!(back.level() < f.params.max_level());
}

#[test]
fn seeded_ciphertext_round_trip_expands_to_the_same_ciphertext() {
    let f = fx();
    let bytes = f.seeded.to_bytes(&f.params);
    assert_eq!(bytes.len(), f.seeded.serialized_len(&f.params));
    let back = SeededCiphertext::from_bytes(&f.params, &bytes).unwrap();
    assert_eq!(back, f.seeded);
    let full = back.expand(&f.params).unwrap();
    assert_eq!(full, f.seeded.clone().expand(&f.params).unwrap());
    assert!(max_err(&f.decrypt(&full), &f.values) < 1e-6);
}

#[test]
fn plaintext_and_public_key_round_trip() {
    let f = fx();
    let pt = Plaintext::from_bytes(&f.params, &f.pt.to_bytes(&f.params)).unwrap();
    assert_eq!(pt, f.pt);
    let bytes = f.pk.to_bytes(&f.params);
    assert_eq!(bytes.len(), f.pk.serialized_len(&f.params));
    let pk = PublicKey::from_bytes(&f.params, &bytes).unwrap();
    assert_eq!(pk, f.pk);
    let ct = Encryptor::from_seed_insecure(&f.params, &pk, [5; 32])
        .unwrap()
        .encrypt(&f.pt)
        .unwrap();
    assert!(max_err(&f.decrypt(&ct), &f.values) < 1e-6);
}

#[test]
fn evaluation_keys_round_trip_and_still_evaluate() {
    let f = fx();
    let p = &f.params;
    let bytes = f.evk.to_bytes(p);
    assert_eq!(bytes.len(), f.evk.serialized_len(p));
    let evk = EvaluationKeys::from_bytes(p, &bytes).unwrap();
    assert_eq!(evk, f.evk); // includes the recomputed permutations
    // The parts travel separately too.
    let rlk = f.evk.relin.as_ref().unwrap();
    assert_eq!(&RelinKey::from_bytes(p, &rlk.to_bytes(p)).unwrap(), rlk);
    let gk = GaloisKeys::from_bytes(p, &f.evk.galois.to_bytes(p)).unwrap();
    assert_eq!(gk, f.evk.galois);
    assert_eq!(gk.steps(), vec![1, 3, p.slots() - 1]);
    assert!(gk.has_conjugation());

    let ev = evk.into_evaluator(p).unwrap();
    let n = p.slots();
    let sq = ev.mul_relin_rescale(&f.ct, &f.ct).unwrap();
    let want: Vec<f64> = f.values.iter().map(|x| x * x).collect();
    assert!(max_err(&f.decrypt(&sq), &want) < 1e-5);
    for step in STEPS {
        let r = ev.rotate(&f.ct, step).unwrap();
        let want: Vec<f64> = (0..n)
            .map(|i| f.values[(i as i64 + step).rem_euclid(n as i64) as usize])
            .collect();
        assert!(max_err(&f.decrypt(&r), &want) < 1e-5, "step {step}");
    }
    let c = ev.conjugate(&f.ct).unwrap();
    assert!(max_err(&f.decrypt(&c), &f.values) < 1e-5);
    // A bundle without relinearization key is valid, and smaller.
    let no_relin = EvaluationKeys {
        relin: None,
        galois: f.evk.galois.clone(),
    };
    let b = no_relin.to_bytes(p);
    assert_eq!(EvaluationKeys::from_bytes(p, &b).unwrap(), no_relin);
    assert_eq!(b.len() + rlk.serialized_len(p) - HEADER_LEN, bytes.len());
}

#[test]
fn seeded_ciphertext_is_about_half_a_full_one() {
    let f = fx();
    let (s, c) = (
        f.seeded.serialized_len(&f.params),
        f.ct.serialized_len(&f.params),
    );
    let ratio = s as f64 / c as f64;
    assert!((0.49..0.51).contains(&ratio), "{s} / {c} = {ratio}");
    // Bit packing: 55 + 3·40-ish bits per coefficient pair instead of 4·64.
    let unpacked = 2 * f.params.n() * (f.params.max_level() + 1) * 8;
    assert!((c as f64) < 0.72 * unpacked as f64, "{c} vs {unpacked}");
}

#[test]
fn wrong_parameters_are_rejected() {
    let (f, t) = (fx(), tiny());
    let bytes = f.ct.to_bytes(&f.params);
    assert_eq!(
        Ciphertext::from_bytes(&t.params, &bytes),
        Err(WireError::FingerprintMismatch {
            expected: t.params.fingerprint(),
            found: f.params.fingerprint()
        })
    );
    // Encoding against the wrong parameters yields a header that nobody accepts.
    let wrong = f.ct.to_bytes(&t.params);
    assert_eq!(wrong.len(), HEADER_LEN);
    assert_eq!(f.ct.serialized_len(&t.params), HEADER_LEN);
    assert!(Ciphertext::from_bytes(&t.params, &wrong).is_err());
    assert!(matches!(
        Ciphertext::from_bytes(&f.params, &wrong),
        Err(WireError::Truncated { offset: 16, .. })
    ));
    assert!(EvaluationKeys::from_bytes(&f.params, &f.evk.to_bytes(&t.params)).is_err());
    // CkksError carries wire errors.
    let e: CkksError = WireError::BadMagic { found: *b"XXXX" }.into();
    assert!(e.to_string().contains("magic"));
}

#[test]
fn a_tensor_travels_unrelinearized_and_decrypts() {
    let f = fx();
    let p = &f.params;
    let ev = Evaluator::new(p, None, GaloisKeys::default()).unwrap();
    let t = ev.tensor(&f.ct, &f.ct).unwrap();
    assert_eq!(t.degree(), 2);
    let bytes = t.to_bytes(p);
    assert_eq!(bytes[16 + 9], 2, "degree byte after level and scale");
    let back = Ciphertext::from_bytes(p, &bytes).unwrap();
    assert_eq!(back, t);
    let want: Vec<f64> = f.values.iter().map(|x| x * x).collect();
    let err = f
        .decrypt(&back)
        .iter()
        .zip(&want)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(err < 1e-6, "{err}");
    // A degree-3 tensor (the product times a fresh ciphertext) travels and
    // decrypts to x³ as well.
    let t3 = ev.tensor(&t, &f.ct).unwrap();
    assert_eq!(t3.degree(), 3);
    let bytes3 = t3.to_bytes(p);
    assert_eq!(bytes3[16 + 9], 3);
    let back3 = Ciphertext::from_bytes(p, &bytes3).unwrap();
    assert_eq!(back3, t3);
    let err3 = f
        .decrypt(&back3)
        .iter()
        .zip(&f.values)
        .fold(0.0f64, |m, (a, x)| m.max((a - x * x * x).abs()));
    assert!(err3 < 1e-6, "{err3}");
    // It is only ever decrypted: relinearizing it is refused.
    assert!(matches!(
        ev.relinearize(&t3),
        Err(CkksError::Degree { degree: 3, .. })
    ));
    // Degree 4 does not exist: neither as a product nor on the wire.
    assert!(matches!(
        ev.tensor(&t3, &f.ct),
        Err(CkksError::Degree { degree: 4, .. })
    ));
    for bad in [0u8, 4, 255] {
        let mut b = bytes.clone();
        b[16 + 9] = bad;
        assert_eq!(
            Ciphertext::from_bytes(p, &b),
            Err(WireError::InvalidByte {
                offset: 25,
                what: "degree",
                found: bad,
                allowed: "1 to 3"
            })
        );
    }
    // A degree-2 ciphertext cannot be rotated before relinearization.
    assert!(matches!(
        ev.rotate(&t, 1),
        Err(CkksError::Degree {
            op: "rotate",
            degree: 2
        })
    ));
}

#[test]
fn header_and_length_errors_are_specific() {
    let f = fx();
    let p = &f.params;
    let bytes = f.ct.to_bytes(p);
    let with = |i: usize, v: u8| {
        let mut b = bytes.clone();
        b[i] = v;
        Ciphertext::from_bytes(p, &b)
    };
    assert!(matches!(with(0, b'X'), Err(WireError::BadMagic { .. })));
    assert!(matches!(
        with(4, 1),
        Err(WireError::UnsupportedVersion {
            found: 1,
            supported: 2
        })
    ));
    assert!(matches!(
        with(6, 2),
        Err(WireError::WrongKind { found: 2, .. })
    ));
    assert!(matches!(
        with(7, 1),
        Err(WireError::InvalidByte { offset: 7, .. })
    ));
    assert!(matches!(
        with(16, 9),
        Err(WireError::LevelOutOfRange {
            offset: 16,
            level: 9,
            ..
        })
    ));
    assert!(matches!(
        SeededCiphertext::from_bytes(p, &bytes),
        Err(WireError::WrongKind {
            expected: ObjectKind::SeededCiphertext,
            found: 1
        })
    ));
    for scale in [f64::NAN, f64::INFINITY, -1.0, 0.5, 1e300] {
        let mut b = bytes.clone();
        b[17..25].copy_from_slice(&scale.to_bits().to_le_bytes());
        assert!(
            matches!(
                Ciphertext::from_bytes(p, &b),
                Err(WireError::ScaleOutOfRange { offset: 17, .. })
            ),
            "scale {scale}"
        );
    }
    assert!(matches!(
        Ciphertext::from_bytes(p, &bytes[..bytes.len() - 1]),
        Err(WireError::Truncated { .. })
    ));
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(
        Ciphertext::from_bytes(p, &longer),
        Err(WireError::TrailingBytes {
            offset: bytes.len(),
            extra: 1,
            kind: ObjectKind::Ciphertext
        })
    );
    assert!(matches!(
        Ciphertext::from_bytes(p, &[]),
        Err(WireError::Truncated { offset: 0, .. })
    ));
}

/// Overwrites the `bits`-bit residue packed LSB-first at bit 0 of `b[at..]`.
fn put_residue(b: &mut [u8], at: usize, bits: u32, v: u64) {
    for k in 0..bits as usize {
        let (byte, bit) = (at + k / 8, k % 8);
        b[byte] = (b[byte] & !(1 << bit)) | ((((v >> k) & 1) as u8) << bit);
    }
}

#[test]
fn coefficient_at_or_above_its_modulus_is_rejected() {
    let f = fx();
    let p = &f.params;
    let q0 = p.q()[0];
    let bits = 64 - q0.leading_zeros();
    let bytes = f.ct.to_bytes(p);
    // c0, limb 0, coefficient 0 starts at byte 26 (header 16, level 1,
    // scale 8, degree 1).
    let with = |v: u64| {
        let mut b = bytes.clone();
        put_residue(&mut b, 26, bits, v);
        Ciphertext::from_bytes(p, &b)
    };
    let too_large = |v: u64| {
        Err(WireError::CoefficientOutOfRange {
            offset: 26,
            poly: "c0",
            limb: 0,
            index: 0,
            value: v,
            modulus: q0,
        })
    };
    assert_eq!(with((1 << bits) - 1), too_large((1 << bits) - 1));
    assert_eq!(with(q0), too_large(q0)); // the bound is strict
    assert!(with(q0 - 1).is_ok());
    // The last coefficient of the last limb of c1 is checked too.
    let last_limb_bits = 64 - p.q()[p.max_level()].leading_zeros();
    let mut b = bytes.clone();
    let at_bit = (b.len() * 8) - last_limb_bits as usize;
    assert_eq!(at_bit % 8, 0, "N·bits is a multiple of 8");
    put_residue(
        &mut b,
        at_bit / 8,
        last_limb_bits,
        u64::MAX >> (64 - last_limb_bits),
    );
    assert!(matches!(
        Ciphertext::from_bytes(p, &b),
        Err(WireError::CoefficientOutOfRange { poly: "c1", index, .. }) if index == p.n() - 1
    ));
}

/// Each key type's digit count is the one its partition fixes: the
/// relinearization key's coarse digits, the Galois keys' fine ones; a body
/// with the other count is refused, with the offset of the count byte.
#[test]
fn digit_counts_follow_the_key_type() {
    let f = fx();
    let p = &f.params;
    assert!(p.relin_dnum() < p.dnum());
    let relin = f.evk.relin.as_ref().unwrap();
    let mut bytes = relin.to_bytes(p);
    assert_eq!(bytes[HEADER_LEN] as usize, p.relin_dnum());
    bytes[HEADER_LEN] = p.dnum() as u8;
    assert_eq!(
        RelinKey::from_bytes(p, &bytes),
        Err(WireError::DigitCountMismatch {
            offset: HEADER_LEN,
            expected: p.relin_dnum(),
            found: p.dnum(),
        })
    );
    // Galois keys: count (u16), element (u32), then the key's count byte.
    let mut bytes = f.evk.galois.to_bytes(p);
    let at = HEADER_LEN + 2 + 4;
    assert_eq!(bytes[at] as usize, p.dnum());
    bytes[at] = p.relin_dnum() as u8;
    assert_eq!(
        GaloisKeys::from_bytes(p, &bytes),
        Err(WireError::DigitCountMismatch {
            offset: at,
            expected: p.dnum(),
            found: p.relin_dnum(),
        })
    );
    // The bundle: presence flag, then the relinearization key.
    let mut bytes = f.evk.to_bytes(p);
    bytes[HEADER_LEN + 1] = p.dnum() as u8;
    assert!(matches!(
        EvaluationKeys::from_bytes(p, &bytes),
        Err(WireError::DigitCountMismatch { offset, expected, .. })
            if offset == HEADER_LEN + 1 && expected == p.relin_dnum()
    ));
}

#[test]
fn galois_elements_are_validated() {
    let f = fx();
    let p = &f.params;
    let bytes = f.evk.galois.to_bytes(p);
    // A Galois key's body (fine digits; the relinearization key has fewer).
    let count = f.evk.galois.steps().len() + f.evk.galois.has_conjugation() as usize;
    let ksk = (bytes.len() - HEADER_LEN - 2) / count - 4;
    // Body: count (u16) at 16, then element (u32) + key per entry.
    let first = 18;
    let second = first + 4 + ksk;
    let with = |at: usize, g: u32| {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&g.to_le_bytes());
        GaloisKeys::from_bytes(p, &b)
    };
    let two_n = 2 * p.n() as u32;
    assert!(matches!(
        with(first, 6),
        Err(WireError::InvalidGaloisElement {
            offset: 18,
            element: 6,
            ..
        })
    ));
    assert!(matches!(
        with(first, two_n + 1),
        Err(WireError::InvalidGaloisElement { .. })
    ));
    assert!(matches!(
        with(first, 3),
        Err(WireError::UnsupportedGaloisElement { element: 3, .. })
    ));
    // Entry 2 repeating entry 1's element (5 = rotation by 1) is not canonical.
    assert!(matches!(
        with(second, 5),
        Err(WireError::NonCanonicalGaloisOrder { element: 5, .. })
    ));
    // A valid but different element decodes under its own step, with its
    // own recomputed permutation (the key material then simply is wrong).
    let g25 = with(first, 25).unwrap(); // 25 = 5^2: rotation by 2
    assert_eq!(g25.steps()[0], 2);
    let mut count = bytes.clone();
    count[16..18].copy_from_slice(&u16::MAX.to_le_bytes());
    assert!(matches!(
        GaloisKeys::from_bytes(p, &count),
        Err(WireError::TooManyGaloisKeys { .. })
    ));
}

/// One way to damage a buffer.
#[derive(Clone, Debug)]
enum Damage {
    Flip(Vec<(usize, u8)>),
    Cut(usize),
    Extend(Vec<u8>),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        prop::collection::vec((any::<usize>(), 1u8..=255), 1..6).prop_map(Damage::Flip),
        any::<usize>().prop_map(Damage::Cut),
        prop::collection::vec(any::<u8>(), 1..40).prop_map(Damage::Extend),
    ]
}

fn apply(bytes: &[u8], d: &Damage) -> Vec<u8> {
    let mut b = bytes.to_vec();
    match d {
        Damage::Flip(flips) => flips.iter().for_each(|&(i, x)| {
            // Half the flips land in the first 64 bytes (header and first fields).
            let i = if i % 2 == 0 { i % 64 } else { i % b.len() };
            b[i] ^= x;
        }),
        Damage::Cut(at) => b.truncate(at % b.len()),
        Damage::Extend(tail) => b.extend_from_slice(tail),
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn damaged_ciphertext_is_refused_or_reencodes_identically(d in damage()) {
        let f = fx();
        for original in [f.ct.to_bytes(&f.params), f.seeded.to_bytes(&f.params)] {
            let b = apply(&original, &d);
            prop_assert!(check_all_decoders(&f.params, &b).is_ok());
            if let Ok(ct) = Ciphertext::from_bytes(&f.params, &b) {
                prop_assert_eq!(ct.to_bytes(&f.params), b);
            }
        }
    }

    #[test]
    fn damaged_evaluation_keys_are_refused_or_reencode_identically(d in damage()) {
        let f = fx();
        let b = apply(&f.evk.to_bytes(&f.params), &d);
        match EvaluationKeys::from_bytes(&f.params, &b) {
            Ok(k) => prop_assert_eq!(k.to_bytes(&f.params), b),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

/// The brief fuzz run: the fuzz target's oracle over a few thousand random
/// and mutated inputs at the tiny preset (where whole objects are small).
#[test]
fn brief_fuzz_run_with_the_fuzz_target_oracle() {
    let t = tiny();
    let p = &t.params;
    let corpus = [
        t.ct.to_bytes(p),
        t.seeded.to_bytes(p),
        t.pt.to_bytes(p),
        t.pk.to_bytes(p),
        t.evk.relin.as_ref().unwrap().to_bytes(p),
        t.evk.galois.to_bytes(p),
        t.evk.to_bytes(p),
        t.ct.to_trimmed_bytes(
            p,
            Trim {
                c0_bits: 6,
                c1_bits: 2,
            },
        )
        .unwrap(),
        t.seeded.to_trimmed_bytes(p, 4).unwrap(),
    ];
    for c in &corpus {
        assert_eq!(
            check_all_decoders(p, c),
            Ok(1),
            "valid encodings decode as exactly one type"
        );
    }
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let (mut accepted, runs) = (0, 4000);
    for _ in 0..runs {
        let base = &corpus[rng.random_range(0..corpus.len())];
        let mut b = base.clone();
        match rng.random_range(0..5) {
            0 => {
                // Random bytes, sometimes behind a valid header.
                let len = rng.random_range(0..600);
                b = (0..len).map(|_| rng.random()).collect();
                if rng.random_bool(0.5) && len >= HEADER_LEN {
                    b[..HEADER_LEN].copy_from_slice(&base[..HEADER_LEN]);
                }
            }
            1 => {
                for _ in 0..rng.random_range(1..4) {
                    let i = rng.random_range(0..b.len());
                    b[i] ^= 1 << rng.random_range(0..8);
                }
            }
            2 => b.truncate(rng.random_range(0..b.len())),
            3 => b.extend((0..rng.random_range(1..20)).map(|_| rng.random::<u8>())),
            _ => {
                // Splice: another object's header (or kind byte) on this body.
                let other = &corpus[rng.random_range(0..corpus.len())];
                b[6] = other[6];
            }
        }
        accepted += check_all_decoders(p, &b).expect("decoders must round-trip what they accept");
    }
    // Single-bit flips in packed residues often stay valid: the Ok path is exercised.
    println!("brief fuzz run: {accepted} of {runs} inputs decoded");
    assert!(accepted > 100, "only {accepted} of {runs} inputs decoded");
}

/// Sizes at the paper's parameters (recorded in docs/wire-format.md).
#[test]
fn paper_parameter_sizes() {
    let p = Params::paper();
    let n = p.n();
    let bits: Vec<usize> = p
        .q()
        .iter()
        .chain(p.special_primes())
        .map(|q| 64 - q.leading_zeros() as usize)
        .collect();
    let q_poly: usize = bits[..p.q().len()].iter().map(|b| n * b / 8).sum();
    let full_poly: usize = bits.iter().map(|b| n * b / 8).sum();
    let ksk = 1 + p.dnum() * 2 * full_poly;
    // The relinearization key: digits {q_0}, {q_1, q_2} instead of three.
    assert_eq!((p.dnum(), p.relin_dnum()), (3, 2));
    let rk = 1 + p.relin_dnum() * 2 * full_poly;
    let mut kg = KeyGenerator::from_seed_insecure(&p, [4; 32]);
    let sk = Arc::new(kg.secret_key());
    let rlk = kg.relin_key(&sk).unwrap();
    let gk = kg.galois_keys(&sk, &[1], false).unwrap();
    let pt = Encoder::new(&p)
        .encode(&[0.5], p.max_level(), p.default_scale())
        .unwrap();
    let seeded = SymmetricEncryptor::from_seed_insecure(&p, sk.clone(), [6; 32])
        .unwrap()
        .encrypt_seeded(&pt)
        .unwrap();
    let ct = seeded.clone().expand(&p).unwrap();
    assert_eq!(ct.serialized_len(&p), 16 + 10 + 2 * q_poly);
    assert_eq!(ct.to_bytes(&p).len(), 16 + 10 + 2 * q_poly);
    assert_eq!(seeded.serialized_len(&p), 16 + 9 + 32 + q_poly);
    assert_eq!(rlk.serialized_len(&p), 16 + rk);
    assert_eq!(gk.serialized_len(&p), 16 + 2 + 4 + ksk);
    let evk = EvaluationKeys {
        relin: Some(rlk),
        galois: gk,
    };
    assert_eq!(evk.to_bytes(&p).len(), 16 + 1 + rk + 2 + 4 + ksk);
    println!(
        "paper: bits {bits:?} dnum {} relin {} | ct {} | seeded {} | relin {} | one Galois key {} | evk(relin + 1 rotation) {}",
        p.dnum(),
        p.relin_dnum(),
        ct.serialized_len(&p),
        seeded.serialized_len(&p),
        16 + rk,
        4 + ksk,
        evk.serialized_len(&p),
    );
}

#[test]
fn tiny_fuzzing_preset_is_valid() {
    let p = tiny_insecure_params();
    assert_eq!(p.n(), 16);
    assert!(tiny().ct.serialized_len(&p) < 400);
}
