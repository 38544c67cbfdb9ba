//! The trimmed wire forms (kinds 8 and 9): round trips, the error trimming
//! adds against `Trim::added_error` (measured over every slot), the budget
//! rule, sizes, and refusal of malformed bytes. Keys from fixed seeds:
//! INSECURE by design.

use flatcrypt::ckks::wire::fuzzing::{check_all_decoders, tiny_insecure_params};
use flatcrypt::ckks::wire::{Expect, HEADER_LEN, ObjectKind};
use flatcrypt::ckks::*;
use std::sync::{Arc, OnceLock};

/// Keys and a fresh ciphertext at one level (fixed seeds).
struct Fixture {
    params: Params,
    dec: Decryptor,
    ct: Ciphertext,
    seeded: SeededCiphertext,
}

impl Fixture {
    fn new(params: Params, level: usize) -> Fixture {
        let mut kg = KeyGenerator::from_seed_insecure(&params, [9; 32]);
        let sk = Arc::new(kg.secret_key());
        let values: Vec<f64> = (0..params.slots())
            .map(|i| ((i * 37 % 101) as f64 - 50.0) / 25.0)
            .collect();
        let pt = Encoder::new(&params)
            .encode(&values, level, params.default_scale())
            .unwrap();
        let mut ske = SymmetricEncryptor::from_seed_insecure(&params, sk.clone(), [2; 32]).unwrap();
        Fixture {
            dec: Decryptor::from_seed_insecure(&params, sk, [3; 32]).unwrap(),
            ct: ske.encrypt(&pt).unwrap(),
            seeded: ske.encrypt_seeded(&pt).unwrap(),
            params,
        }
    }

    fn decrypt(&self, ct: &Ciphertext) -> Vec<f64> {
        self.dec.decrypt_decode(ct).unwrap()
    }
}

/// The layout's parameters: N = 2^14, q = 60, 20, 56, 56 bits, P = 60 bits,
/// Δ = 2^56; the downlink ciphertext at level 1 (Q_1 ≈ 2^80).
fn downlink() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| Fixture::new(Params::new(ParamsLiteral::for_depth(14, 2, 56)).unwrap(), 1))
}

/// The same parameters, the uplink ciphertext at the top level.
fn uplink() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let p = Params::new(ParamsLiteral::for_depth(14, 2, 56)).unwrap();
        let top = p.max_level();
        Fixture::new(p, top)
    })
}

/// The fuzz target's tiny preset (N = 16), top level.
fn tiny() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let p = tiny_insecure_params();
        let top = p.max_level();
        Fixture::new(p, top)
    })
}

#[test]
fn untrimmed_round_trip_is_exact_and_trimmed_ones_reencode_identically() {
    for f in [tiny(), downlink()] {
        let p = &f.params;
        let b = f.ct.to_trimmed_bytes(p, Trim::NONE).unwrap();
        assert_eq!(
            Ciphertext::from_trimmed_bytes(p, &b).unwrap(),
            (f.ct.clone(), Trim::NONE)
        );
        let b = f.seeded.to_trimmed_bytes(p, 0).unwrap();
        let (back, k) = SeededCiphertext::from_trimmed_bytes(p, &b).unwrap();
        assert_eq!((&back, k), (&f.seeded, 0));
        let trim = Trim {
            c0_bits: 7,
            c1_bits: 3,
        };
        let b = f.ct.to_trimmed_bytes(p, trim).unwrap();
        assert_eq!(
            b.len(),
            Ciphertext::trimmed_len(p, f.ct.level(), trim).unwrap()
        );
        let (ct, got) = Ciphertext::from_trimmed_bytes(p, &b).unwrap();
        assert_eq!(got, trim);
        assert_ne!(ct, f.ct);
        assert_eq!(ct.to_trimmed_bytes(p, trim).unwrap(), b);
        let b = f.seeded.to_trimmed_bytes(p, 9).unwrap();
        assert_eq!(
            b.len(),
            SeededCiphertext::trimmed_len(p, f.seeded.level(), 9).unwrap()
        );
        let (s, k) = SeededCiphertext::from_trimmed_bytes(p, &b).unwrap();
        assert_eq!(k, 9);
        assert_eq!(s.to_trimmed_bytes(p, 9).unwrap(), b);
        // c1 still comes from the same seed: only c0 changed.
        let c1 = |ct: Ciphertext| {
            let b = ct.to_bytes(p);
            b[26 + (b.len() - 26) / 2..].to_vec() // 26 header bytes, then c0, c1
        };
        assert_eq!(
            c1(s.expand(p).unwrap()),
            c1(f.seeded.clone().expand(p).unwrap())
        );
    }
}

/// Measured slot errors of trimmed ciphertexts against the formula, at the
/// layout's downlink (level 1) and uplink (top level, seeded). Over
/// n = N/2 = 8192 slots the sample standard deviation has a relative
/// standard error √((κ − 1)/(4n)), κ the kurtosis: 3 for the Gaussian δ0
/// term, about 6 for δ1·s (a Gaussian whose variance |s(ζ)|² is near
/// exponential over the slots), so ≤ 1.24 %; the formula uses the mean
/// secret weight 2N/3, from which a key's weight differs by a relative
/// √(2N/9)/(2N/3) = 0.55 % standard deviation (0.28 % on the standard
/// deviation). Six of each: 9 %.
#[test]
fn measured_error_matches_the_formula() {
    const TOLERANCE: f64 = 6.0 * 0.0124 + 6.0 * 0.0028;
    let check = |f: &Fixture, trimmed: &Ciphertext, original: &Ciphertext, trim: Trim| {
        let (got, want) = (f.decrypt(trimmed), f.decrypt(original));
        let err: Vec<f64> = got.iter().zip(&want).map(|(a, b)| a - b).collect();
        let std = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
        let max = err.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let predicted = trim.added_error(&f.params, original.scale());
        let ratio = std / predicted.std;
        println!(
            "trim {trim:?} at level {}: std {std:.3e} predicted {:.3e} (ratio {ratio:.4}), max {max:.3e}, bound {:.3e}",
            original.level(),
            predicted.std,
            predicted.bound
        );
        assert!((ratio - 1.0).abs() <= TOLERANCE, "{trim:?}: ratio {ratio}");
        assert!(
            max <= predicted.bound,
            "{trim:?}: max {max} above the bound"
        );
    };
    let f = downlink();
    let p = &f.params;
    for trim in [
        Trim {
            c0_bits: 30,
            c1_bits: 0,
        },
        Trim {
            c0_bits: 0,
            c1_bits: 24,
        },
        Trim {
            c0_bits: 30,
            c1_bits: 24,
        },
        Trim::for_budget(p, 1, f.ct.scale(), 1e-6),
    ] {
        let b = f.ct.to_trimmed_bytes(p, trim).unwrap();
        let (ct, _) = Ciphertext::from_trimmed_bytes(p, &b).unwrap();
        check(f, &ct, &f.ct, trim);
    }
    let f = uplink();
    let p = &f.params;
    let trim = Trim::for_budget_seeded(p, p.max_level(), f.seeded.scale(), 1e-6);
    assert!(trim.c0_bits > 0 && trim.c1_bits == 0, "{trim:?}");
    let b = f.seeded.to_trimmed_bytes(p, trim.c0_bits).unwrap();
    let (s, _) = SeededCiphertext::from_trimmed_bytes(p, &b).unwrap();
    check(
        f,
        &s.expand(p).unwrap(),
        &f.seeded.clone().expand(p).unwrap(),
        trim,
    );
}

#[test]
fn the_budget_picks_the_largest_trims_within_the_bound() {
    let p = &downlink().params;
    let scale = p.default_scale();
    for max_error in [1e-9, 1e-6, 1e-4] {
        let t = Trim::for_budget(p, 1, scale, max_error);
        assert!(t.added_error(p, scale).bound <= max_error);
        // One more bit anywhere leaves the budget, and no split drops more.
        for more in [
            Trim {
                c0_bits: t.c0_bits + 1,
                ..t
            },
            Trim {
                c1_bits: t.c1_bits + 1,
                ..t
            },
        ] {
            assert!(more.added_error(p, scale).bound > max_error, "{more:?}");
        }
        let total = t.c0_bits + t.c1_bits;
        for c1_bits in 0..=total + 1 {
            let c0_bits = total + 1 - c1_bits;
            let other = Trim { c0_bits, c1_bits };
            assert!(
                other.added_error(p, scale).bound > max_error,
                "{other:?} beats {t:?}"
            );
        }
        let s = Trim::for_budget_seeded(p, 1, scale, max_error);
        assert_eq!(s.c1_bits, 0);
        assert!(s.c0_bits >= t.c0_bits);
        println!("budget {max_error:e}: {t:?} (seeded: {s:?})");
    }
    assert_eq!(Trim::NONE.added_error(p, scale).bound, 0.0);
    for bad in [f64::NAN, -1.0, 0.0] {
        assert_eq!(Trim::for_budget(p, 1, scale, bad), Trim::NONE);
    }
    // Levels and trims that do not exist.
    let top = p.max_level();
    assert_eq!(Trim::max_bits(p, top + 1), 0);
    assert_eq!(Trim::for_budget(p, top + 1, scale, 1e-4), Trim::NONE);
    assert_eq!(Ciphertext::trimmed_len(p, top + 1, Trim::NONE), None);
    let over = Trim {
        c0_bits: 0,
        c1_bits: Trim::max_bits(p, 1) + 1,
    };
    assert_eq!(Ciphertext::trimmed_len(p, 1, over), None);
    assert_eq!(SeededCiphertext::trimmed_len(p, 1, over.c1_bits), None);
    // No budget trims more than the format carries.
    let all = Trim::for_budget(p, 1, scale, f64::INFINITY);
    assert_eq!(all.c0_bits, Trim::max_bits(p, 1));
}

/// Sizes at the layout's parameters (recorded in docs/wire-format.md).
#[test]
fn sizes_at_the_layouts_parameters() {
    let (down, up) = (downlink(), uplink());
    let p = &down.params;
    let n = p.n();
    let bits = |l: usize| Trim::max_bits(p, l) + 1;
    let trim = Trim {
        c0_bits: 30,
        c1_bits: 24,
    };
    let b1 = bits(1);
    let len = down.ct.to_trimmed_bytes(p, trim).unwrap().len();
    assert_eq!(len, HEADER_LEN + 11 + (2 * b1 as usize - 54) * n / 8);
    let full = down.ct.serialized_len(p);
    let top = p.max_level();
    let seeded = up.seeded.serialized_len(p);
    let k0 = Trim::for_budget_seeded(p, top, p.default_scale(), 1e-6).c0_bits;
    let seeded_trimmed = up.seeded.to_trimmed_bytes(p, k0).unwrap().len();
    assert_eq!(
        seeded_trimmed,
        HEADER_LEN + 42 + (bits(top) - k0) as usize * n / 8
    );
    println!(
        "level 1: ⌈log2 Q⌉ = {b1}, full {full} B, trimmed {trim:?} {len} B ({:.3}); \
         top: ⌈log2 Q⌉ = {}, seeded {seeded} B, trimmed c0 by {k0} bits {seeded_trimmed} B ({:.3})",
        len as f64 / full as f64,
        bits(top),
        seeded_trimmed as f64 / seeded as f64
    );
}

#[test]
fn malformed_trimmed_bytes_are_refused_with_the_reason() {
    let f = tiny();
    let p = &f.params;
    let max = Trim::max_bits(p, f.ct.level());
    let trim = Trim {
        c0_bits: 5,
        c1_bits: 2,
    };
    let bytes = f.ct.to_trimmed_bytes(p, trim).unwrap();
    let with = |i: usize, v: u8| {
        let mut b = bytes.clone();
        b[i] = v;
        Ciphertext::from_trimmed_bytes(p, &b)
    };
    assert_eq!(
        with(25, max as u8 + 1).unwrap_err(),
        WireError::TrimOutOfRange {
            offset: 25,
            poly: "c0",
            bits: max + 1,
            max
        }
    );
    assert!(matches!(
        with(26, 255),
        Err(WireError::TrimOutOfRange {
            offset: 26,
            poly: "c1",
            ..
        })
    ));
    assert!(matches!(
        with(16, 9),
        Err(WireError::LevelOutOfRange { offset: 16, .. })
    ));
    assert!(matches!(
        with(6, 1),
        Err(WireError::WrongKind {
            expected: ObjectKind::TrimmedCiphertext,
            found: 1
        })
    ));
    assert!(matches!(
        Ciphertext::from_bytes(p, &bytes),
        Err(WireError::WrongKind { found: 8, .. })
    ));
    assert!(matches!(
        with(8, bytes[8] ^ 1),
        Err(WireError::FingerprintMismatch { .. })
    ));
    // Another c1 trim changes c1's length: N/8 bytes more or fewer.
    assert!(matches!(
        with(26, 1),
        Err(WireError::Truncated { what: "c1", needed, available, .. }) if needed == available + p.n() / 8
    ));
    // (zero quotients, valid at any width, so the length is what fails)
    let mut b = bytes.clone();
    let c1_at = 27 + p.n() * (max as usize + 1 - 5) / 8;
    b[c1_at..].fill(0);
    b[26] = 3;
    assert!(matches!(
        Ciphertext::from_trimmed_bytes(p, &b),
        Err(WireError::TrailingBytes { extra, .. }) if extra == p.n() / 8
    ));
    let mut b = bytes.clone();
    b[17..25].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
    assert!(matches!(
        Ciphertext::from_trimmed_bytes(p, &b),
        Err(WireError::ScaleOutOfRange { offset: 17, .. })
    ));
    // A quotient of all ones: its multiple of 2^5 is ≥ Q.
    let width = (max + 1 - trim.c0_bits) as usize;
    let mut b = bytes.clone();
    for bit in 0..width {
        b[27 + bit / 8] |= 1 << (bit % 8);
    }
    assert_eq!(
        Ciphertext::from_trimmed_bytes(p, &b).unwrap_err(),
        WireError::TrimmedCoefficientOutOfRange {
            offset: 27,
            poly: "c0",
            index: 0,
            trim: 5
        }
    );
    assert!(matches!(
        Ciphertext::from_trimmed_bytes(p, &bytes[..bytes.len() - 1]),
        Err(WireError::Truncated { what: "c1", .. })
    ));
    // The seeded form: trim byte at 25, seed at 26, c0 at 58.
    let s = f.seeded.to_trimmed_bytes(p, 4).unwrap();
    let mut b = s.clone();
    b[25] = max as u8 + 1;
    assert!(matches!(
        SeededCiphertext::from_trimmed_bytes(p, &b),
        Err(WireError::TrimOutOfRange { offset: 25, .. })
    ));
    assert!(matches!(
        SeededCiphertext::from_trimmed_bytes(p, &s[..40]),
        Err(WireError::Truncated { what: "seed", .. })
    ));
    // Encoding refuses what it cannot trim.
    let too_far = Trim {
        c0_bits: max + 1,
        c1_bits: 0,
    };
    assert_eq!(
        f.ct.to_trimmed_bytes(p, too_far).unwrap_err(),
        CkksError::TrimOutOfRange {
            poly: "c0",
            bits: max + 1,
            max
        }
    );
    assert!(matches!(
        f.ct.to_trimmed_bytes(&downlink().params, trim),
        Err(CkksError::ParamsMismatch { .. })
    ));
    assert!(f.seeded.to_trimmed_bytes(p, max + 1).is_err());
    let ev = Evaluator::new(p, None, GaloisKeys::default()).unwrap();
    let tensor = ev.tensor(&f.ct, &f.ct).unwrap();
    assert_eq!(
        tensor.to_trimmed_bytes(p, trim).unwrap_err(),
        CkksError::Degree {
            op: "to_trimmed_bytes",
            degree: 2
        }
    );
}

#[test]
fn trimmed_encodings_pass_the_fuzz_oracle() {
    let f = tiny();
    let p = &f.params;
    let trim = Trim {
        c0_bits: 6,
        c1_bits: 1,
    };
    for valid in [
        f.ct.to_trimmed_bytes(p, trim).unwrap(),
        f.seeded.to_trimmed_bytes(p, 3).unwrap(),
    ] {
        assert_eq!(check_all_decoders(p, &valid), Ok(1));
        // Every single-bit flip is refused or re-encodes to itself.
        for i in 0..valid.len() * 8 {
            let mut b = valid.clone();
            b[i / 8] ^= 1 << (i % 8);
            assert!(check_all_decoders(p, &b).is_ok(), "flip of bit {i}");
        }
    }
}

#[test]
fn a_receiver_refuses_a_larger_trim_or_another_header_than_it_planned() {
    let f = tiny();
    let p = &f.params;
    let trim = Trim {
        c0_bits: 6,
        c1_bits: 2,
    };
    let b = f.ct.to_trimmed_bytes(p, trim).unwrap();
    let here = Expect {
        level: f.ct.level(),
        scale: f.ct.scale(),
        degree: 1,
    };
    let other = Expect { level: 0, ..here };
    let (reply, got, i) =
        TrimmedReply::from_trimmed_bytes_expecting(p, &b, &[other, here], trim).unwrap();
    assert_eq!((got, i), (trim, 1));
    assert_eq!(
        reply.into_ciphertext(p),
        Ciphertext::from_trimmed_bytes(p, &b).unwrap().0
    );
    let less = Trim { c1_bits: 1, ..trim };
    assert_eq!(
        TrimmedReply::from_trimmed_bytes_expecting(p, &b, &[here], less).unwrap_err(),
        WireError::UnexpectedTrim {
            found: trim,
            max: less
        }
    );
    assert!(matches!(
        TrimmedReply::from_trimmed_bytes_expecting(p, &b, &[other], trim),
        Err(WireError::UnexpectedHeader { .. })
    ));
}

/// A reply decrypted as it arrived (c0 in coefficient form, added after
/// the inverse transform) decrypts to exactly what its NTT form does,
/// flooded (same flooding seed) or not, on every fixture.
#[test]
fn a_trimmed_reply_decrypts_as_its_ciphertext_does() {
    let trim = Trim {
        c0_bits: 5,
        c1_bits: 3,
    };
    let flooding = Flooding::default();
    for f in [tiny(), downlink(), uplink()] {
        let p = &f.params;
        let b = f.ct.to_trimmed_bytes(p, trim).unwrap();
        let (reply, _) = TrimmedReply::from_trimmed_bytes(p, &b).unwrap();
        let ct = reply.clone().into_ciphertext(p);
        assert_eq!(
            f.dec.decrypt_decode(&reply).unwrap(),
            f.dec.decrypt_decode(&ct).unwrap()
        );
        // The fixture's key (the same seed).
        let sk = Arc::new(KeyGenerator::from_seed_insecure(p, [9; 32]).secret_key());
        let mut a = Decryptor::from_seed_insecure(p, sk.clone(), [4; 32]).unwrap();
        let mut b = Decryptor::from_seed_insecure(p, sk, [4; 32]).unwrap();
        assert_eq!(
            a.decrypt_flooded(&reply, 1e-15, &flooding).unwrap(),
            b.decrypt_flooded(&ct, 1e-15, &flooding).unwrap()
        );
    }
}
