//! The keystream against rand_chacha, the oracle it must match byte for
//! byte, on every kernel this CPU runs.

use super::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

/// One call on a stream.
#[derive(Clone, Debug)]
enum Call {
    Fill(usize),
    U32,
    U64,
}

fn calls() -> impl Strategy<Value = Vec<Call>> {
    let call = prop_oneof![
        3 => (0usize..70).prop_map(Call::Fill),
        2 => (0usize..3000).prop_map(Call::Fill),
        2 => Just(Call::U32),
        2 => Just(Call::U64),
    ];
    proptest::collection::vec(call, 1..40)
}

/// Plays `calls` on ours and on the oracle and compares every output.
fn same_stream<const R: usize, O: Rng>(mut ours: ChaChaRng<R>, mut oracle: O, calls: &[Call]) {
    for call in calls {
        match *call {
            Call::Fill(n) => {
                let (mut a, mut b) = (vec![0u8; n], vec![0u8; n]);
                ours.fill_bytes(&mut a);
                oracle.fill_bytes(&mut b);
                assert_eq!(a, b, "fill_bytes({n}) in {calls:?}");
            }
            Call::U32 => assert_eq!(ours.next_u32(), oracle.next_u32(), "{calls:?}"),
            Call::U64 => assert_eq!(ours.next_u64(), oracle.next_u64(), "{calls:?}"),
        }
    }
}

fn kernels() -> Vec<Kernel> {
    let mut kernels = vec![Kernel::Portable];
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            kernels.push(Kernel::Avx2);
        }
        if Kernel::fastest() == Kernel::Avx512 {
            kernels.push(Kernel::Avx512);
        }
    }
    kernels
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn streams_match_rand_chacha(seed in any::<[u8; 32]>(), calls in calls()) {
        for kernel in kernels() {
            use rand_chacha::{ChaCha8Rng, ChaCha12Rng, ChaCha20Rng};
            let with = ChaChaRng::<8>::with_kernel;
            same_stream(with(seed, kernel), ChaCha8Rng::from_seed(seed), &calls);
            let with = ChaChaRng::<12>::with_kernel;
            same_stream(with(seed, kernel), ChaCha12Rng::from_seed(seed), &calls);
            let with = ChaChaRng::<20>::with_kernel;
            same_stream(with(seed, kernel), ChaCha20Rng::from_seed(seed), &calls);
        }
    }

    #[test]
    fn counters_carry_into_the_high_word(seed in any::<[u8; 32]>(), below in 0u64..40) {
        // Sixteen blocks starting `below` blocks under a 2^32 or 2^64
        // boundary: lanes on both sides of the carry.
        for start in [(1u64 << 32) - below, 0u64.wrapping_sub(below)] {
            let mut oracle = rand_chacha::ChaCha12Rng::from_seed(seed);
            oracle.set_word_pos(start as u128 * 16);
            let mut expected = vec![0u8; 2 * BUF];
            oracle.fill_bytes(&mut expected);
            for kernel in kernels() {
                let mut ours = ChaCha12::at_block(seed, start, kernel);
                let mut got = vec![0u8; 2 * BUF];
                ours.fill_bytes(&mut got);
                prop_assert_eq!(&got, &expected, "start {} {:?}", start, kernel);
            }
        }
    }
}

#[test]
fn chacha20_zero_key_matches_the_reference_vector() {
    // Bernstein's ChaCha20 test vector: zero key, zero nonce, block 0.
    let expected = "76b8e0ada0f13d90405d6ae55386bd28bdd219b8a08ded1aa836efcc8b770dc7\
                    da41597c5157488d7724e03fb8d84a376a43b8f41518a11cc387b669b2ee6586";
    for kernel in kernels() {
        let mut block = [0u8; 64];
        ChaCha20::with_kernel([0; 32], kernel).fill_bytes(&mut block);
        let hex: String = block.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, expected, "{kernel:?}");
    }
}
