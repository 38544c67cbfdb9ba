//! The session codec, key expressions and link settings, without a network.
#![cfg(feature = "net")]

use flatcrypt::closed_loop::net::keys::{Route, check_cloud_name};
use flatcrypt::closed_loop::net::message::{
    DecodeError, ErrorCode, HEADER_BYTES, Header, Kind, MAX_ERROR_TEXT, decode, decode_error,
    encode, encode_error,
};
use flatcrypt::closed_loop::net::{ConfigError, LinkConfig, TlsError, TlsFiles};
use proptest::prelude::*;

fn header(kind: Kind) -> Header {
    Header {
        kind,
        session: 0x0123_4567_89ab_cdef,
        seq: 42,
        fingerprint: u64::MAX - 1,
    }
}

#[test]
fn every_malformation_has_its_error() {
    let good = encode(&header(Kind::Step), b"body", 1 << 20).unwrap();
    assert_eq!(good.len(), HEADER_BYTES + 4);
    assert_eq!(decode(&good, 1 << 20).unwrap().body, b"body");

    assert_eq!(
        decode(&good[..10], 100),
        Err(DecodeError::TooShort { len: 10 })
    );
    let mut bad = good.clone();
    bad[0] ^= 1;
    assert_eq!(decode(&bad, 100), Err(DecodeError::BadMagic));
    let mut bad = good.clone();
    bad[4] = 9;
    assert_eq!(decode(&bad, 100), Err(DecodeError::Version { got: 9 }));
    let mut bad = good.clone();
    bad[6] = 0;
    assert_eq!(decode(&bad, 100), Err(DecodeError::UnknownKind(0)));
    let mut bad = good.clone();
    bad[7] = 1;
    assert_eq!(decode(&bad, 100), Err(DecodeError::Reserved(1)));
    // Truncated body, trailing bytes, announced length over the bound.
    assert_eq!(
        decode(&good[..good.len() - 1], 100),
        Err(DecodeError::LengthMismatch {
            declared: 4,
            actual: 3
        })
    );
    let mut long = good.clone();
    long.push(0);
    assert_eq!(
        decode(&long, 100),
        Err(DecodeError::LengthMismatch {
            declared: 4,
            actual: 5
        })
    );
    let mut huge = good.clone();
    huge[32..36].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(
        decode(&huge, 100),
        Err(DecodeError::Oversized {
            len: u32::MAX as u64,
            max: 100
        })
    );
    assert_eq!(
        encode(&header(Kind::Setup), &[0; 11], 10),
        Err(DecodeError::Oversized { len: 11, max: 10 })
    );
}

#[test]
fn error_bodies_carry_code_and_bounded_text() {
    let (code, text) = decode_error(&encode_error(ErrorCode::Sequence, "seq 3 after 5"));
    assert_eq!(
        (code, text.as_str()),
        (ErrorCode::Sequence, "seq 3 after 5")
    );
    // Cut on a character boundary.
    let long = "é".repeat(MAX_ERROR_TEXT);
    let body = encode_error(ErrorCode::Service, &long);
    assert!(body.len() <= 2 + MAX_ERROR_TEXT);
    let (_, text) = decode_error(&body);
    assert!(long.starts_with(&text) && !text.is_empty());
    assert_eq!(decode_error(&[1]).0, ErrorCode::Unknown);
    assert_eq!(decode_error(&[0x34, 0x12]).0, ErrorCode::Unknown);
}

#[test]
fn key_expressions_round_trip_and_reject_strangers() {
    for route in [
        Route::Setup,
        Route::Step(0),
        Route::Step(u64::MAX),
        Route::Close(77),
    ] {
        assert_eq!(Route::parse("lab-1", &route.key("lab-1")), Some(route));
        assert_eq!(Route::parse("lab-2", &route.key("lab-1")), None);
    }
    assert_eq!(
        Route::Step(255).key("c"),
        "flatcrypt/c/session/00000000000000ff/step"
    );
    for key in [
        "flatcrypt/c",
        "flatcrypt/c/",
        "flatcrypt/c/setup/x",
        "flatcrypt/c/session/ff/step",
        "flatcrypt/c/session/00000000000000FF/step",
        "flatcrypt/c/session/00000000000000ff/jump",
        "other/c/setup",
        "flatcrypt/cc/setup",
    ] {
        assert_eq!(Route::parse("c", key), None, "{key}");
    }
    assert!(check_cloud_name("lab_1-a").is_ok());
    for bad in ["", "a/b", "a*", "$x", &"a".repeat(65)] {
        assert!(check_cloud_name(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn link_settings_are_checked_before_any_socket() {
    let ok = LinkConfig::connect(vec!["tcp/127.0.0.1:7447".into()]);
    assert!(ok.check().is_ok());
    let mut none = ok.clone();
    none.connect.clear();
    assert!(matches!(none.check(), Err(ConfigError::NoEndpoint(_))));
    let mut tls_without_files = ok.clone();
    tls_without_files.connect = vec!["tls/127.0.0.1:7447".into()];
    assert!(matches!(
        tls_without_files.check(),
        Err(ConfigError::Protocol {
            expected: "tcp",
            ..
        })
    ));
    let dir = std::env::temp_dir().join(format!("flatcrypt-net-message-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let not_pem = dir.join("x.pem");
    std::fs::write(&not_pem, "hello").unwrap();
    let files = TlsFiles {
        cert: not_pem.clone(),
        key: not_pem.clone(),
        ca: not_pem.clone(),
    };
    let mut plain_with_files = ok.clone();
    plain_with_files.tls = Some(files.clone());
    assert!(matches!(
        plain_with_files.check(),
        Err(ConfigError::Protocol {
            expected: "tls",
            ..
        })
    ));
    let mut tls = tls_without_files.clone();
    tls.tls = Some(files);
    assert!(matches!(
        tls.check(),
        Err(ConfigError::Tls(TlsError::NotPem { .. }))
    ));
    tls.tls = Some(TlsFiles {
        cert: dir.join("missing.pem"),
        key: not_pem.clone(),
        ca: not_pem,
    });
    assert!(matches!(
        tls.check(),
        Err(ConfigError::Tls(TlsError::Unreadable { .. }))
    ));
    let mut zero = ok;
    zero.connect_timeout = std::time::Duration::ZERO;
    assert!(matches!(zero.check(), Err(ConfigError::OutOfRange { .. })));
    std::fs::remove_dir_all(dir).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any header and body survive the codec.
    #[test]
    fn codec_round_trips(
        kind in prop::sample::select(vec![Kind::Setup, Kind::Step, Kind::Close, Kind::Ok, Kind::Error]),
        session in any::<u64>(), seq in any::<u64>(), fingerprint in any::<u64>(),
        body in prop::collection::vec(any::<u8>(), 0..2000),
    ) {
        let h = Header { kind, session, seq, fingerprint };
        let bytes = encode(&h, &body, 2000).unwrap();
        let msg = decode(&bytes, 2000).unwrap();
        prop_assert_eq!(msg.header, h);
        prop_assert_eq!(msg.body, &body[..]);
    }

    /// Arbitrary bytes never panic the decoder, and what it accepts
    /// re-encodes to the same bytes.
    #[test]
    fn arbitrary_bytes_decode_or_fail_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        if let Ok(msg) = decode(&bytes, 1000) {
            prop_assert_eq!(encode(&msg.header, msg.body, 1000).unwrap(), bytes);
        }
    }
}
