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
