//! The in-process framed transport: round trips, bounds, a closed peer.

use flatcrypt::closed_loop::transport::{
    ByteCounters, DEFAULT_MAX_FRAME, InProcess, Transport, TransportError,
};
use std::thread;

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

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

    /// Arbitrary frame sequences arrive intact and in order in process.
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

        let total: usize = frames.iter().map(Vec::len).sum();
        proptest::prop_assert_eq!(b.counters().received, total as u64);
    }
}
