//! Transport-level faults on loopback: raw bytes on the cloud's TCP port,
//! and a cloud stopped and restarted on the same endpoint.
#![cfg(feature = "net")]

mod net_support;

use flatcrypt::closed_loop::net::{Client, NetError};
use net_support::*;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::time::{Duration, Instant};

/// Write `bytes` to the port as a raw TCP peer, then hang up after reading
/// whatever the cloud answers (bounded by a read timeout).
fn raw_peer(port: u16, bytes: &[u8]) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(300)))
        .unwrap();
    s.set_write_timeout(Some(Duration::from_secs(2))).unwrap();
    // The cloud may hang up mid-write: that is a correct answer too.
    let _ = s.write_all(bytes);
    let _ = s.shutdown(Shutdown::Write);
    let mut sink = [0u8; 4096];
    let _ = s.read(&mut sink);
}

#[test]
fn raw_bytes_on_the_port_leave_the_cloud_serving() {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let (server, _) = start(server_config(&endpoint), Sum::default());
    let mut before = open(&endpoint, 0);

    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut random = |n: usize| -> Vec<u8> {
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect()
    };
    // Zenoh frames a TCP stream with 2-byte little-endian lengths.
    let mut oversized_prefix = vec![0xFF, 0xFF];
    oversized_prefix.extend(random(100));
    let mut u64_prefix = u64::MAX.to_le_bytes().to_vec();
    u64_prefix.extend(random(100));
    let mut lying_prefix = 60_000u16.to_le_bytes().to_vec();
    lying_prefix.extend(random(10));
    let cases = [
        random(64 << 10),
        random(3),
        oversized_prefix,
        u64_prefix,
        lying_prefix,
        vec![],
        b"GET / HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
    ];
    for bytes in &cases {
        raw_peer(port, bytes);
    }
    // A raw peer that connects and says nothing, held open meanwhile.
    let silent = TcpStream::connect(("127.0.0.1", port)).unwrap();

    // The open session goes on, and a new plant gets served.
    assert_eq!(total(&before.step(&[3]).unwrap().body), 3);
    let mut next = open(&endpoint, 10);
    assert_eq!(total(&next.step(&[1]).unwrap().body), 11);
    drop(silent);
    let stats = server.stats();
    assert_eq!(stats.open_sessions, 2);
    assert_eq!(
        stats.rejected.total(),
        0,
        "garbage never reached the session layer"
    );
}

#[test]
fn a_restarted_cloud_is_rejoined_with_a_fresh_session() {
    let endpoint = tcp_endpoint();
    let (server, _) = start(server_config(&endpoint), Sum::default());
    let mut plant = open(&endpoint, 0);
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 1);
    server.shutdown();

    // Cloud down: the step fails fast or times out, never hangs.
    let t = Instant::now();
    let down = plant.step(&[1]).unwrap_err();
    assert!(down.is_transient(), "{down}");
    assert!(t.elapsed() < Duration::from_secs(4));

    let (server, events) = start(server_config(&endpoint), Sum::default());
    // Zenoh re-opens the link by itself; the next step reaches the new
    // cloud, which does not know the old session.
    let deadline = Instant::now() + Duration::from_secs(10);
    let lost = loop {
        match plant.step(&[1]) {
            Err(e) if e.is_transient() && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(50));
            }
            other => break other.unwrap_err(),
        }
    };
    assert!(lost.is_session_lost(), "{lost}");
    assert_eq!(plant.session(), None);
    assert!(matches!(plant.step(&[1]), Err(NetError::NoSession)));

    // Re-open with a fresh setup (the plant would re-key here).
    let mut resumed = None;
    while resumed.is_none() && Instant::now() < deadline {
        resumed = plant.setup(7, &100u64.to_le_bytes()).ok();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(resumed.is_some(), "resumed within the deadline");
    assert_eq!(total(&plant.step(&[1]).unwrap().body), 101);
    let c = plant.counters();
    assert_eq!(c.reconnects, 1);
    assert_eq!(c.sessions_lost, 1);
    assert!(c.timeouts >= 1);
    assert_eq!(server.stats().opened, 1);
    assert_eq!(
        events.lock().unwrap().len(),
        2,
        "opened, then one unknown-session refusal"
    );
}

#[test]
fn a_cloud_that_never_comes_gives_a_bounded_error() {
    let mut config = client_config(&tcp_endpoint());
    config.link.connect_timeout = Duration::from_millis(500);
    let t = Instant::now();
    let err = Client::connect(config).unwrap_err();
    assert!(matches!(err, NetError::Zenoh { .. }), "{err}");
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
}
