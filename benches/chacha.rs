//! Keystream throughput of math::chacha (AVX-512 when present, and the
//! portable kernel) against rand_chacha, the stream it reproduces.
//! Run: `cargo bench --bench chacha`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flatcrypt::math::chacha::ChaChaRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;

/// Bytes per iteration: one 4-KiB fill, as `uniform_from_seed` draws.
const LEN: usize = 4096;

fn rounds<const R: usize, O: Rng + SeedableRng<Seed = [u8; 32]>>(c: &mut Criterion, name: &str) {
    let mut g = c.benchmark_group(format!("chacha{R}"));
    g.throughput(Throughput::Bytes(LEN as u64));
    let mut buf = vec![0u8; LEN];
    let mut ours = ChaChaRng::<R>::from_seed([7; 32]);
    g.bench_function("flatcrypt", |b| {
        b.iter(|| ours.fill_bytes(black_box(&mut buf)))
    });
    let mut portable = ChaChaRng::<R>::from_seed_portable([7; 32]);
    g.bench_function("flatcrypt_portable", |b| {
        b.iter(|| portable.fill_bytes(black_box(&mut buf)))
    });
    let mut oracle = O::from_seed([7; 32]);
    g.bench_function(name, |b| b.iter(|| oracle.fill_bytes(black_box(&mut buf))));
    g.finish();
}

fn chacha(c: &mut Criterion) {
    rounds::<12, rand_chacha::ChaCha12Rng>(c, "rand_chacha");
    rounds::<20, rand_chacha::ChaCha20Rng>(c, "rand_chacha");
}

// No plots: the machine has no system fonts for criterion's plotters backend.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = chacha
}
criterion_main!(benches);
