//! Framed transport: in-process and TCP round trips, hostile peers.

use flatcrypt::closed_loop::transport::{
    ByteCounters, DEFAULT_MAX_FRAME, InProcess, Tcp, Transport, TransportError,
};
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::thread;
use std::time::Duration;

/// The cloud side of the tests: reverse every frame until the plant hangs up.
fn reverse_until_closed(mut link: impl Transport) -> ByteCounters {
    loop {
        match link.recv() {
            Ok(mut frame) => {
                frame.reverse();
                link.send(&frame).unwrap();
            }
            Err(TransportError::Closed) => return link.counters(),
            Err(e) => panic!("cloud: {e}"),
        }
    }
}

fn exchange(plant: &mut impl Transport) {
    let frames: Vec<Vec<u8>> = vec![
        vec![],
        vec![1, 2, 3],
        (0..=255).cycle().take(100_000).collect(),
    ];
    let before = plant.counters();
    for frame in &frames {
        plant.send(frame).unwrap();
        let back = plant.recv().unwrap();
        let mut expected = frame.clone();
        expected.reverse();
        assert_eq!(back, expected);
    }
    let moved = plant.counters().since(&before);
    assert_eq!(moved.sent, 100_003);
    assert_eq!(moved.received, 100_003);
    assert_eq!(moved.frames_sent, 3);
    assert_eq!(moved.frames_received, 3);
}

#[test]
fn in_process_round_trip_and_closed_peer() {
    let (mut plant, cloud) = InProcess::pair(DEFAULT_MAX_FRAME);
    let server = thread::spawn(move || reverse_until_closed(cloud));
    exchange(&mut plant);
    plant.send(&[0; 11]).unwrap();
    assert_eq!(plant.recv().unwrap(), vec![0; 11]);
    drop(plant);
    let cloud_counters = server.join().unwrap();
    assert_eq!(cloud_counters.received, 100_003 + 11);

    let (mut small, _other) = InProcess::pair(10);
    assert!(matches!(
        small.send(&[0; 11]),
        Err(TransportError::FrameTooLarge { len: 11, max: 10 })
    ));
    let (mut lonely, other) = InProcess::pair(10);
    drop(other);
    assert!(matches!(lonely.recv(), Err(TransportError::Closed)));
    assert!(matches!(lonely.send(&[1]), Err(TransportError::Closed)));
}

#[test]
fn tcp_round_trip_on_loopback() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = thread::spawn(move || {
        let link = Tcp::accept(&listener, DEFAULT_MAX_FRAME).unwrap();
        reverse_until_closed(link)
        // listener dropped here: the port is released.
    });
    let mut plant = Tcp::connect(addr, DEFAULT_MAX_FRAME).unwrap();
    plant
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    exchange(&mut plant);
    drop(plant);
    let cloud = server.join().unwrap();
    assert_eq!(cloud.sent, 100_003);
}

/// A raw peer writes `bytes` and hangs up; returns what the framed side sees.
fn recv_from_raw_peer(bytes: Vec<u8>, max_frame: u64) -> Result<Vec<u8>, TransportError> {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let peer = thread::spawn(move || {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(&bytes).unwrap();
    });
    let mut link = Tcp::accept(&listener, max_frame).unwrap();
    link.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    peer.join().unwrap();
    link.recv()
}

#[test]
fn truncated_frames_are_errors() {
    let mut bytes = 100u64.to_le_bytes().to_vec();
    bytes.extend([7u8; 10]);
    assert!(matches!(
        recv_from_raw_peer(bytes, DEFAULT_MAX_FRAME),
        Err(TransportError::Truncated {
            part: "payload",
            expected: 100,
            got: 10
        })
    ));
    assert!(matches!(
        recv_from_raw_peer(vec![1, 2, 3], DEFAULT_MAX_FRAME),
        Err(TransportError::Truncated {
            part: "header",
            expected: 8,
            got: 3
        })
    ));
    assert!(matches!(
        recv_from_raw_peer(vec![], DEFAULT_MAX_FRAME),
        Err(TransportError::Closed)
    ));
}

#[test]
fn oversized_length_prefix_is_rejected_without_allocating() {
    let bytes = u64::MAX.to_le_bytes().to_vec();
    assert!(matches!(
        recv_from_raw_peer(bytes, DEFAULT_MAX_FRAME),
        Err(TransportError::FrameTooLarge { len: u64::MAX, .. })
    ));
    let mut bytes = 5u64.to_le_bytes().to_vec();
    bytes.extend([0u8; 5]);
    assert!(matches!(
        recv_from_raw_peer(bytes, 4),
        Err(TransportError::FrameTooLarge { len: 5, max: 4 })
    ));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

    /// Arbitrary frame sequences arrive intact and in order over both links.
    #[test]
    fn arbitrary_frames_arrive_intact(
        frames in proptest::collection::vec(proptest::collection::vec(proptest::num::u8::ANY, 0..5000), 0..20),
    ) {
        let (mut a, mut b) = InProcess::pair(DEFAULT_MAX_FRAME);
        for f in &frames {
            a.send(f).unwrap();
        }
        for f in &frames {
            proptest::prop_assert_eq!(&b.recv().unwrap(), f);
        }

        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let sent = frames.clone();
        let peer = thread::spawn(move || {
            let mut link = Tcp::connect(addr, DEFAULT_MAX_FRAME).unwrap();
            for f in &sent {
                link.send(f).unwrap();
            }
        });
        let mut link = Tcp::accept(&listener, DEFAULT_MAX_FRAME).unwrap();
        link.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        for f in &frames {
            proptest::prop_assert_eq!(&link.recv().unwrap(), f);
        }
        proptest::prop_assert!(matches!(link.recv(), Err(TransportError::Closed)));
        peer.join().unwrap();
        let total: usize = frames.iter().map(Vec::len).sum();
        proptest::prop_assert_eq!(link.counters().received, total as u64);
    }
}
