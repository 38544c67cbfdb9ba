//! The session layer over loopback Zenoh: parallel sessions, freeing, and
//! hostile requests sent by another Zenoh session to the cloud's keys.
#![cfg(feature = "net")]

mod net_support;

use flatcrypt::closed_loop::net::keys::Route;
use flatcrypt::closed_loop::net::message::{
    HEADER_BYTES, Header, Kind, decode, decode_error, encode,
};
use flatcrypt::closed_loop::net::{ErrorCode, NetError, ServerEvent};
use net_support::*;
use std::sync::atomic::Ordering;
use std::time::Duration;
use zenoh::Wait;

#[test]
fn parallel_sessions_with_ciphertext_sized_messages_then_an_empty_table() {
    let endpoint = tcp_endpoint();
    let service = Sum {
        pad: 250_000,
        ..Sum::default()
    };
    let live = service.live.clone();
    let (server, _events) = start(server_config(&endpoint), service);

    // Two plants at once, each 10 samples of 300 kB up and ~250 kB down.
    let plants: Vec<_> = (0..2u64)
        .map(|p| {
            let endpoint = endpoint.clone();
            std::thread::spawn(move || {
                let mut client = open(&endpoint, 1000 * p);
                let up = vec![1u8; 300_000];
                for k in 1..=10u64 {
                    let reply = client.step(&up).unwrap();
                    assert_eq!(reply.body.len(), 250_008);
                    assert_eq!(total(&reply.body), 1000 * p + 300_000 * k);
                }
                let c = client.counters();
                assert_eq!(c.rtt_count, 10);
                assert_eq!(
                    c.bytes_up,
                    (HEADER_BYTES + 8 + 10 * (HEADER_BYTES + 300_000)) as u64
                );
                assert_eq!(
                    c.bytes_down,
                    (HEADER_BYTES + 5 + 10 * (HEADER_BYTES + 250_008)) as u64
                );
                client.close().unwrap();
                assert!(matches!(client.step(&[1]), Err(NetError::NoSession)));
            })
        })
        .collect();
    for p in plants {
        p.join().unwrap();
    }
    assert_eq!(server.stats().open_sessions, 0);

    // Twenty sessions that come and go, four at a time.
    for round in 0..5 {
        let mut clients: Vec<_> = (0..4).map(|i| open(&endpoint, round * 10 + i)).collect();
        for (i, c) in clients.iter_mut().enumerate() {
            assert_eq!(
                total(&c.step(&[2]).unwrap().body),
                round * 10 + i as u64 + 2
            );
        }
        assert_eq!(server.stats().open_sessions, 4);
        for mut c in clients {
            c.close().unwrap();
        }
    }
    let stats = server.stats();
    assert_eq!(stats.opened, 2 + 20);
    assert_eq!(stats.closed, 2 + 20);
    assert_eq!(stats.open_sessions, 0);
    assert_eq!(
        live.load(Ordering::SeqCst),
        0,
        "every session state dropped"
    );
    assert_eq!(stats.rejected.total(), 0);
}

#[test]
fn a_vanished_plant_is_freed_after_the_idle_timeout() {
    let endpoint = tcp_endpoint();
    let mut config = server_config(&endpoint);
    config.idle_timeout = Duration::from_millis(300);
    let service = Sum::default();
    let live = service.live.clone();
    let (server, events) = start(config, service);
    let mut stays = open(&endpoint, 0);
    let vanishes = open(&endpoint, 0);
    let gone = vanishes.session().unwrap();
    drop(vanishes);
    // The one that keeps stepping is kept.
    for _ in 0..15 {
        stays.step(&[1]).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(eventually(Duration::from_secs(3), || server
        .stats()
        .open_sessions
        == 1));
    assert_eq!(server.stats().expired, 1);
    assert_eq!(live.load(Ordering::SeqCst), 1);
    assert!(
        events
            .lock()
            .unwrap()
            .contains(&ServerEvent::Expired { session: gone })
    );
    stays.step(&[1]).unwrap();
}

/// Another Zenoh session on the cloud's endpoint (not a flatcrypt client).
fn intruder(endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("listen/endpoints", "[]".into()),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    zenoh::open(c).wait().unwrap()
}

/// Query `key` with `payload`; the reply's bytes, or `None` without one.
fn ask(z: &zenoh::Session, key: &str, payload: Vec<u8>) -> Option<Vec<u8>> {
    let replies = z
        .get(key)
        .payload(payload)
        .timeout(Duration::from_secs(2))
        .wait()
        .unwrap();
    let reply = replies.recv_timeout(Duration::from_secs(3)).ok()??;
    Some(reply.result().ok()?.payload().to_bytes().into_owned())
}

/// The error code of a reply.
fn code(reply: Option<Vec<u8>>) -> ErrorCode {
    let bytes = reply.expect("a reply");
    let msg = decode(&bytes, 1 << 20).expect("replies decode");
    assert_eq!(msg.header.kind, Kind::Error);
    decode_error(msg.body).0
}

#[test]
fn hostile_requests_are_refused_counted_and_harmless() {
    let endpoint = tcp_endpoint();
    let mut config = server_config(&endpoint);
    config.link.max_body = 1 << 20;
    let service = Sum::default();
    let live = service.live.clone();
    let (server, _events) = start(config, service);
    let mut plant = open(&endpoint, 0);
    let mut other = open(&endpoint, 100);
    let id = plant.session().unwrap();
    plant.step(&[1]).unwrap(); // seq 1
    let z = intruder(&endpoint);
    let setup_key = Route::Setup.key("cloud");
    let step_key = Route::Step(id).key("cloud");
    let h = |kind, session, seq, fingerprint| Header {
        kind,
        session,
        seq,
        fingerprint,
    };
    let msg = |header: Header, body: &[u8]| encode(&header, body, usize::MAX).unwrap();

    let mut random = 0x9e37_79b9_7f4a_7c15u64;
    let garbage: Vec<u8> = (0..5000)
        .map(|_| {
            random ^= random << 13;
            random ^= random >> 7;
            random ^= random << 17;
            random as u8
        })
        .collect();
    let good_step = msg(h(Kind::Step, id, 5, 7), &[1]);
    let mut huge_prefix = good_step.clone();
    huge_prefix[32..36].copy_from_slice(&u32::MAX.to_le_bytes());
    let cases: Vec<(&str, String, Vec<u8>, ErrorCode)> = vec![
        (
            "garbage",
            setup_key.clone(),
            garbage.clone(),
            ErrorCode::Malformed,
        ),
        ("garbage", step_key.clone(), garbage, ErrorCode::Malformed),
        ("empty", step_key.clone(), vec![], ErrorCode::Malformed),
        (
            "truncated",
            step_key.clone(),
            good_step[..good_step.len() - 1].to_vec(),
            ErrorCode::Malformed,
        ),
        (
            "huge length prefix",
            step_key.clone(),
            huge_prefix,
            ErrorCode::Oversized,
        ),
        (
            "oversized body",
            step_key.clone(),
            msg(h(Kind::Step, id, 6, 7), &vec![0; (1 << 20) + 1]),
            ErrorCode::Oversized,
        ),
        (
            "bad setup body",
            setup_key.clone(),
            msg(h(Kind::Setup, 0, 0, 7), b"short"),
            ErrorCode::Service,
        ),
        (
            "wrong fingerprint",
            step_key.clone(),
            msg(h(Kind::Step, id, 7, 8), &[1]),
            ErrorCode::Fingerprint,
        ),
        (
            "replayed",
            step_key.clone(),
            msg(h(Kind::Step, id, 1, 7), &[1]),
            ErrorCode::Sequence,
        ),
        (
            "unknown session",
            Route::Step(id ^ 1).key("cloud"),
            msg(h(Kind::Step, id ^ 1, 9, 7), &[1]),
            ErrorCode::UnknownSession,
        ),
        (
            "header/key session mismatch",
            step_key.clone(),
            msg(h(Kind::Step, id ^ 1, 9, 7), &[1]),
            ErrorCode::Misrouted,
        ),
        (
            "step on the setup key",
            setup_key.clone(),
            msg(h(Kind::Step, id, 9, 7), &[1]),
            ErrorCode::Misrouted,
        ),
        (
            "a reply as a request",
            step_key.clone(),
            msg(h(Kind::Ok, id, 9, 7), &[1]),
            ErrorCode::Misrouted,
        ),
        (
            "unknown key",
            "flatcrypt/cloud/session/xyz".into(),
            vec![1],
            ErrorCode::Misrouted,
        ),
    ];
    for (what, key, payload, expected) in &cases {
        assert_eq!(code(ask(&z, key, payload.clone())), *expected, "{what}");
    }
    // Past Zenoh's own bound (body bound + 64 KiB) the message is dropped
    // before it reaches the cloud: no reply, and the cloud goes on.
    assert_eq!(ask(&z, &step_key, vec![0; 3 << 20]), None);

    let r = server.stats().rejected;
    assert_eq!(r.malformed, 4);
    assert_eq!(r.oversized, 2);
    assert_eq!(r.service, 1);
    assert_eq!(r.fingerprint, 1);
    assert_eq!(r.sequence, 1);
    assert_eq!(r.unknown_session, 1);
    assert_eq!(r.misrouted, 4);
    assert_eq!(r.total(), cases.len() as u64);

    // The plant's next sequence number (2) was never burnt by the intruder
    // (its valid-fingerprint step 5 was refused as oversized before the
    // sequence check): both sessions go on.
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 2);
    assert_eq!(total(&other.step(&[1]).unwrap().body), 101);

    // A refusal by the service keeps the session; a panic frees only it.
    let refused = plant.step(&[0xFF]).unwrap_err();
    assert!(
        matches!(
            refused,
            NetError::Rejected {
                code: ErrorCode::Service,
                ..
            }
        ),
        "{refused}"
    );
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 3);
    let panicked = plant.step(&[0xFE]).unwrap_err();
    assert!(matches!(
        panicked,
        NetError::Rejected {
            code: ErrorCode::Service,
            ..
        }
    ));
    let lost = plant.step(&[1]).unwrap_err();
    assert!(lost.is_session_lost(), "{lost}");
    assert_eq!(plant.session(), None);
    assert_eq!(total(&other.step(&[1]).unwrap().body), 102);
    assert_eq!(live.load(Ordering::SeqCst), 1);
    assert_eq!(server.stats().open_sessions, 1);
    // A new session for the plant.
    plant.setup(7, &0u64.to_le_bytes()).unwrap();
    assert_eq!(plant.counters().reconnects, 1);
    assert_eq!(total(&plant.step(&[4]).unwrap().body), 4);
}

#[test]
fn a_full_table_refuses_new_sessions() {
    let endpoint = tcp_endpoint();
    let mut config = server_config(&endpoint);
    config.max_sessions = 2;
    let (server, _) = start(config, Sum::default());
    let mut a = open(&endpoint, 0);
    let _b = open(&endpoint, 0);
    let mut c = flatcrypt::closed_loop::net::Client::connect(client_config(&endpoint)).unwrap();
    let busy = c.setup(7, &0u64.to_le_bytes()).unwrap_err();
    assert!(
        matches!(
            busy,
            NetError::Rejected {
                code: ErrorCode::Busy,
                ..
            }
        ),
        "{busy}"
    );
    a.close().unwrap();
    c.setup(7, &0u64.to_le_bytes()).unwrap();
    assert_eq!(server.stats().rejected.busy, 1);
}

#[test]
fn cloud_and_plants_meet_at_a_router() {
    use flatcrypt::closed_loop::net::{Client, LinkConfig, Router, Server};
    let at = tcp_endpoint();
    let _router = Router::start(&LinkConfig::listen(vec![at.clone()])).unwrap();
    // The cloud listens nowhere: it connects to the router, as the plants do.
    let mut config = server_config(&at);
    config.link = LinkConfig::connect(vec![at.clone()]);
    let service = Sum::default();
    let server = Server::start(config, service, |_| {}).unwrap();
    let mut a = open(&at, 0);
    let mut b = Client::connect(client_config(&at)).unwrap();
    b.setup(7, &50u64.to_le_bytes()).unwrap();
    for k in 1..=3 {
        assert_eq!(total(&a.step(&[1]).unwrap().body), k);
        assert_eq!(
            total(&b.step(&vec![1; 200_000]).unwrap().body),
            50 + 200_000 * k
        );
    }
    assert_eq!(server.stats().open_sessions, 2);
}

#[test]
fn a_late_reply_is_a_timeout_and_the_session_goes_on() {
    let endpoint = tcp_endpoint();
    let (_server, _) = start(server_config(&endpoint), Sum::default());
    let mut plant = open(&endpoint, 0);
    let t = std::time::Instant::now();
    let late = plant
        .step_within(&[0xFD], Duration::from_millis(100))
        .unwrap_err();
    assert!(matches!(late, NetError::Timeout { .. }), "{late}");
    assert!(
        t.elapsed() < Duration::from_millis(290),
        "{:?}",
        t.elapsed()
    );
    // The cloud finished the late step (its state advanced), then serves
    // the next one in order.
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 0xFD + 1);
    assert_eq!(plant.counters().timeouts, 1);
}
