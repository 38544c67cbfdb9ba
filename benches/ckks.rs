//! Criterion benchmarks of the CKKS core at Params::paper() (N = 2^14,
//! q = 60, 40, 40 bits, one 60-bit special prime), single-threaded.
//! Run: `cargo bench --bench ckks`.

use criterion::{Criterion, criterion_group, criterion_main};
use flatcrypt::ckks::*;
use std::hint::black_box;
use std::sync::Arc;

fn ckks(c: &mut Criterion) {
    let params = Params::paper();
    let mut kg = KeyGenerator::from_seed_insecure(&params, [42; 32]);
    let sk = Arc::new(kg.secret_key());
    let pk = kg.public_key(&sk).unwrap();
    let rlk = kg.relin_key(&sk).unwrap();
    let gk = kg.galois_keys(&sk, &[1], false).unwrap();
    let enc = Encoder::new(&params);
    let mut pke = Encryptor::from_seed_insecure(&params, &pk, [1; 32]).unwrap();
    let mut ske = SymmetricEncryptor::from_seed_insecure(&params, sk.clone(), [2; 32]).unwrap();
    let dec = Decryptor::from_seed_insecure(&params, sk, [3; 32]).unwrap();
    let ev = Evaluator::new(&params, Some(rlk), gk).unwrap();
    let (l, s) = (params.max_level(), params.default_scale());
    let values: Vec<f64> = (0..params.slots())
        .map(|i| ((i % 17) as f64 - 8.0) / 8.0)
        .collect();
    let pt = enc.encode(&values, l, s).unwrap();
    let ct = pke.encrypt(&pt).unwrap();
    let ct_mul = ev.mul(&ct, &ct).unwrap();

    let mut g = c.benchmark_group("ckks_paper");
    g.sample_size(20);
    g.bench_function("encode", |b| {
        b.iter(|| enc.encode(black_box(&values), l, s).unwrap())
    });
    g.bench_function("encrypt_pk", |b| {
        b.iter(|| pke.encrypt(black_box(&pt)).unwrap())
    });
    g.bench_function("encrypt_seeded", |b| {
        b.iter(|| ske.encrypt_seeded(black_box(&pt)).unwrap())
    });
    g.bench_function("decrypt", |b| {
        b.iter(|| dec.decrypt_decode(black_box(&ct)).unwrap())
    });
    g.bench_function("add", |b| b.iter(|| ev.add(black_box(&ct), &ct).unwrap()));
    g.bench_function("mul_plain", |b| {
        b.iter(|| ev.mul_plain(black_box(&ct), &pt).unwrap())
    });
    g.bench_function("mul_relin_rescale", |b| {
        b.iter(|| ev.mul_relin_rescale(black_box(&ct), &ct).unwrap())
    });
    g.bench_function("rotate", |b| {
        b.iter(|| ev.rotate(black_box(&ct), 1).unwrap())
    });
    g.bench_function("rescale", |b| {
        b.iter(|| ev.rescale(black_box(&ct_mul)).unwrap())
    });
    g.finish();
}

// No plots: the machine has no system fonts for criterion's plotters backend.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = ckks
}
criterion_main!(benches);
