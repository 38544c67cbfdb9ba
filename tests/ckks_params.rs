//! Parameter checking: presets, security refusals, inconsistent sets.
use flatcrypt::ckks::*;

fn lit(log_n: u32, q: Vec<u32>, p: Vec<u32>, security: SecurityLevel) -> ParamsLiteral {
    ParamsLiteral {
        log_n,
        moduli: ModuliSpec::Bits(q),
        special: ModuliSpec::Bits(p),
        log_scale: 40,
        secret: SecretDistribution::UniformTernary,
        security,
        dnum: None,
    }
}

#[test]
fn presets_are_valid() {
    let p = Params::paper();
    assert_eq!(p.n(), 1 << 14);
    assert_eq!(p.max_level(), 2);
    assert_eq!(p.security_bits(), 256); // log2 QP ≈ 200 ≤ 237
    assert!((p.log_qp() - 200.0).abs() < 0.1);
    let t = Params::insecure_test();
    assert_eq!(t.security_bits(), 0);
    assert_ne!(p.fingerprint(), t.fingerprint());
    assert_eq!(p.fingerprint(), Params::paper().fingerprint());
}

#[test]
fn insecure_set_is_refused_naming_the_limit() {
    let err = Params::new(lit(
        13,
        vec![60, 40, 40, 40, 40],
        vec![60],
        SecurityLevel::Bits128,
    ))
    .unwrap_err();
    assert!(
        matches!(
            err,
            ParamsError::Insecure {
                limit: 218,
                n: 8192,
                level: 128,
                ..
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("218") && msg.contains("280") && msg.contains("8192"),
        "{msg}"
    );
    // The same set (280 bits) is accepted when explicitly insecure, and at N = 2^14 (≤ 305: 192-bit).
    assert!(
        Params::new(lit(
            13,
            vec![60, 40, 40, 40, 40],
            vec![60],
            SecurityLevel::Insecure
        ))
        .is_ok()
    );
    assert_eq!(
        Params::new(lit(
            14,
            vec![60, 40, 40, 40, 40],
            vec![60],
            SecurityLevel::Bits128
        ))
        .unwrap()
        .security_bits(),
        192
    );
    assert!(matches!(
        Params::new(lit(14, vec![60, 40, 40], vec![60], SecurityLevel::Bits256)),
        Ok(p) if p.security_bits() == 256
    ));
}

#[test]
fn inconsistent_sets_are_refused() {
    let base = lit(12, vec![50, 40], vec![50], SecurityLevel::Insecure);
    let good = Params::new(base.clone()).unwrap();
    let q = good.q().to_vec();
    type Case = (ParamsLiteral, fn(&ParamsError) -> bool);
    let cases: Vec<Case> = vec![
        (
            ParamsLiteral {
                log_n: 20,
                ..base.clone()
            },
            |e| matches!(e, ParamsError::LogNOutOfRange { .. }),
        ),
        (
            ParamsLiteral {
                moduli: ModuliSpec::Primes(vec![q[0], q[0]]),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::DuplicatePrime { .. }),
        ),
        (
            ParamsLiteral {
                moduli: ModuliSpec::Primes(vec![q[0] + 2]),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::NotNttFriendly { .. }),
        ),
        (
            ParamsLiteral {
                special: ModuliSpec::Bits(vec![30]),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::SpecialTooSmall { .. }),
        ),
        (
            ParamsLiteral {
                log_scale: 45,
                ..base.clone()
            },
            |e| matches!(e, ParamsError::ScaleTooLarge { .. }),
        ),
        (
            ParamsLiteral {
                special: ModuliSpec::Bits(vec![]),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::EmptyModuli { .. }),
        ),
        (
            ParamsLiteral {
                dnum: Some(5),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::InvalidDnum { .. }),
        ),
        (
            ParamsLiteral {
                dnum: Some(1),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::SpecialTooSmall { .. }),
        ),
        (
            ParamsLiteral {
                moduli: ModuliSpec::Bits(vec![70]),
                ..base.clone()
            },
            |e| matches!(e, ParamsError::BitSizeOutOfRange { .. }),
        ),
        (
            ParamsLiteral {
                log_n: 9,
                security: SecurityLevel::Bits128,
                ..base.clone()
            },
            |e| matches!(e, ParamsError::LogNOutOfRange { .. }),
        ),
    ];
    for (l, ok) in cases {
        let e = Params::new(l.clone()).unwrap_err();
        assert!(ok(&e), "{l:?} gave {e:?}");
    }
}

#[test]
fn generated_primes_are_near_the_requested_size() {
    let p = Params::paper();
    for (&q, bits) in p.q().iter().zip([60, 40, 40]) {
        assert!(((q as f64).log2() - bits as f64).abs() < 0.01);
    }
}

/// The relinearization digits: the coarsest consecutive groups of modulus
/// ≤ P·Δ·2^-10 (never more than the Galois keys' digits), and the fine
/// ones when Δ < 2^31 (additions then rescale pending products to ≈ Δ
/// before they are relinearized).
#[test]
fn relinearization_digits_follow_the_budget() {
    let primes = |p: &Params| p.relin_digit_primes();
    // Paper: 60 + 41 = 101 > 90 bits, 41 + 41 = 82 ≤ 90: {q0}, {q1, q2}.
    let paper = Params::paper();
    assert_eq!((paper.dnum(), paper.relin_dnum()), (3, 2));
    assert_eq!(primes(&paper), vec![1, 2]);
    // Insecure test preset (P = 55 bits, budget 85): {q0}, {q1, q2}, {q3}.
    assert_eq!(primes(&Params::insecure_test()), vec![1, 2, 1]);
    // Two special primes (P ≈ 120 bits, budget 150): 60+40+40 = 140, then 40+40.
    let two = Params::new(lit(
        14,
        vec![60, 40, 40, 40, 40],
        vec![60, 60],
        SecurityLevel::Insecure,
    ))
    .unwrap();
    assert_eq!((two.dnum(), primes(&two)), (3, vec![3, 2]));
    // Δ = 2^30 < 2^31: the budget has no Δ headroom, the fine digits stay.
    let small = Params::new(ParamsLiteral {
        log_scale: 30,
        ..lit(13, vec![50, 30, 30, 30], vec![50], SecurityLevel::Insecure)
    })
    .unwrap();
    assert_eq!((small.dnum(), small.relin_dnum()), (4, 4));
    // One digit already (dnum = 1, P as large as the chain): stays one.
    let one = Params::new(ParamsLiteral {
        dnum: Some(1),
        ..lit(13, vec![50, 40], vec![50, 41], SecurityLevel::Insecure)
    })
    .unwrap();
    assert_eq!((one.dnum(), one.relin_dnum()), (1, 1));
}

#[test]
fn chains_for_large_scales_take_a_second_base_prime() {
    let bits = |p: &Params| -> Vec<u32> {
        p.q()
            .iter()
            .map(|&q| (q as f64).log2().round() as u32)
            .collect()
    };
    // Up to Δ = 2^51 one 60-bit base prime holds Δ·2^(4 + headroom + 1).
    let paper_like = Params::new(ParamsLiteral::for_depth(14, 2, 40)).unwrap();
    assert_eq!(bits(&paper_like), vec![60, 40, 40]);
    // The default scale: a 20-bit prime joins the base; 192-bit secure.
    let default = Params::new(ParamsLiteral::for_depth(14, 2, DEFAULT_LOG_SCALE)).unwrap();
    assert_eq!(bits(&default), vec![60, 20, 56, 56]);
    assert!(default.security_bits() >= 128);
    // Δ = 2^60 is a valid parameter set now (the top prime has 60 bits).
    assert!(Params::new(ParamsLiteral::for_depth(14, 2, 60)).is_ok());
}

#[test]
fn a_scale_above_the_top_prime_is_refused_naming_its_size() {
    let e = Params::new(ParamsLiteral {
        log_scale: 60,
        ..lit(14, vec![60, 40, 40], vec![60], SecurityLevel::Bits128)
    })
    .unwrap_err();
    assert_eq!(
        e,
        ParamsError::ScaleTooLarge {
            log_scale: 60,
            max: 40
        }
    );
    assert!(e.to_string().contains("1..=40"), "{e}");
}
