//! Criterion benchmarks of the CKKS core at Params::paper() (N = 2^14,
//! q = 60, 40, 40 bits, one 60-bit special prime), single-threaded.
//! Run: `cargo bench --bench ckks` (`-- math/` for the ring kernels only,
//! `-- hoisting/` for six rotations one by one vs hoisted at the Δ = 2^56
//! chain, `-- wire/` for the plain vs trimmed wire forms there).

use criterion::{Criterion, criterion_group, criterion_main};
use flatcrypt::ckks::*;
use flatcrypt::math::modular::Modulus;
use flatcrypt::math::ntt::NttPlan;
use flatcrypt::math::poly::{Ntt, RnsPoly};
use flatcrypt::math::rns::BasisConverter;
use flatcrypt::math::sampler::uniform_from_seed;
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

/// The ring kernels under key switching, at the same primes: NTTs per
/// prime size, the ModUp lift (one 60-bit prime to the rest), the fused
/// ModDown+rescale conversion ({q_2, P} to {q_0, q_1}), the P·d lift, and
/// seed expansion.
fn math(c: &mut Criterion) {
    let params = Params::paper();
    let n = params.n();
    let primes: Vec<u64> = params
        .q()
        .iter()
        .chain(params.special_primes())
        .copied()
        .collect();
    let moduli: Vec<Modulus> = primes.iter().map(|&p| Modulus::new(p).unwrap()).collect();
    let q = &moduli[..params.q().len()];
    let x = uniform_from_seed(&[5; 32], &moduli, n);
    let mut g = c.benchmark_group("math");
    g.sample_size(30);
    for (label, p) in [("ntt_fwd_60", primes[0]), ("ntt_fwd_40", primes[1])] {
        let plan = NttPlan::new(n, p).unwrap();
        let mut a = x.limb(0).iter().map(|&v| v % p).collect::<Vec<_>>();
        g.bench_function(label, |b| b.iter(|| plan.fwd(black_box(&mut a))));
        let inv = label.replace("fwd", "inv");
        g.bench_function(inv.as_str(), |b| b.iter(|| plan.inv(black_box(&mut a))));
    }
    let modup = BasisConverter::new(&moduli[..1], &moduli[1..]).unwrap();
    let mut out = vec![0u64; (moduli.len() - 1) * n];
    g.bench_function("modup_lift_1_to_3", |b| {
        b.iter(|| modup.convert(black_box(x.limb(0)), &mut out))
    });
    let top = [moduli[2], moduli[3]];
    let down = BasisConverter::new(&top, &moduli[..2]).unwrap();
    let input: Vec<u64> = x.limb(2).iter().chain(x.limb(3)).copied().collect();
    let mut out = vec![0u64; 2 * n];
    g.bench_function("moddown_rescale_2_to_2", |b| {
        b.iter(|| down.convert(black_box(&input), &mut out))
    });
    let consts: Vec<_> = q.iter().map(|m| m.shoup(primes[3])).collect();
    let d = RnsPoly::<Ntt>::from_raw(n, x.data()[..q.len() * n].to_vec()).unwrap();
    let mut acc = x.clone();
    g.bench_function("add_scaled_3_limbs", |b| {
        b.iter(|| acc.add_scaled_assign(black_box(&d), &consts, q))
    });
    g.bench_function("uniform_from_seed_3_limbs", |b| {
        b.iter(|| uniform_from_seed(black_box(&[9; 32]), q, n))
    });
    g.finish();
}

/// Six rotations of one ciphertext, one by one vs hoisted (one ModUp of
/// c1 shared), at N = 2^14, the Δ = 2^56 chain of depth 2 (q = 60, 20, 56,
/// 56 bits, P = 60 bits: four single-prime digits), top level.
fn hoisting(c: &mut Criterion) {
    let params = Params::new(ParamsLiteral::for_depth(14, 2, 56)).unwrap();
    let steps = [1i64, 2, 3, 4, 5, 6];
    let mut kg = KeyGenerator::from_seed_insecure(&params, [42; 32]);
    let sk = Arc::new(kg.secret_key());
    let gk = kg.galois_keys(&sk, &steps, false).unwrap();
    let mut ske = SymmetricEncryptor::from_seed_insecure(&params, sk, [2; 32]).unwrap();
    let ev = Evaluator::new(&params, None, gk).unwrap();
    let values: Vec<f64> = (0..params.slots()).map(|i| (i % 7) as f64 / 7.0).collect();
    let pt = Encoder::new(&params)
        .encode(&values, params.max_level(), params.default_scale())
        .unwrap();
    let ct = ske.encrypt(&pt).unwrap();
    let mut g = c.benchmark_group("hoisting");
    g.sample_size(10);
    g.bench_function("rotate_6_one_by_one", |b| {
        b.iter(|| {
            steps
                .iter()
                .map(|&s| ev.rotate(black_box(&ct), s).unwrap())
                .collect::<Vec<_>>()
        })
    });
    g.bench_function("rotate_6_hoisted", |b| {
        b.iter(|| ev.rotate_many(black_box(&ct), &steps).unwrap())
    });
    g.finish();
}

/// The downlink's wire forms at the Δ = 2^56 chain, level 1 (Q ≈ 2^81):
/// plain (NTT residues) vs trimmed (c0 by 30 bits, c1 by 24: CRT, rounding,
/// packing and back); and the trimmed seeded uplink at the top level.
fn wire(c: &mut Criterion) {
    let params = Params::new(ParamsLiteral::for_depth(14, 2, 56)).unwrap();
    let mut kg = KeyGenerator::from_seed_insecure(&params, [42; 32]);
    let sk = Arc::new(kg.secret_key());
    let mut ske = SymmetricEncryptor::from_seed_insecure(&params, sk, [2; 32]).unwrap();
    let values: Vec<f64> = (0..params.slots()).map(|i| (i % 7) as f64 / 7.0).collect();
    let pt = Encoder::new(&params)
        .encode(&values, 1, params.default_scale())
        .unwrap();
    let ct = ske.encrypt(&pt).unwrap();
    let trim = Trim {
        c0_bits: 30,
        c1_bits: 24,
    };
    let (plain, trimmed) = (
        ct.to_bytes(&params),
        ct.to_trimmed_bytes(&params, trim).unwrap(),
    );
    let mut g = c.benchmark_group("wire");
    g.sample_size(20);
    g.bench_function("level1_encode_plain", |b| {
        b.iter(|| black_box(&ct).to_bytes(&params))
    });
    g.bench_function("level1_encode_trimmed", |b| {
        b.iter(|| black_box(&ct).to_trimmed_bytes(&params, trim).unwrap())
    });
    g.bench_function("level1_decode_plain", |b| {
        b.iter(|| Ciphertext::from_bytes(&params, black_box(&plain)).unwrap())
    });
    g.bench_function("level1_decode_trimmed", |b| {
        b.iter(|| Ciphertext::from_trimmed_bytes(&params, black_box(&trimmed)).unwrap())
    });
    // The uplink: a seeded ciphertext at the top level (Q ≈ 2^193), c0 by 28 bits.
    let top = Encoder::new(&params)
        .encode(&values, params.max_level(), params.default_scale())
        .unwrap();
    let seeded = ske.encrypt_seeded(&top).unwrap();
    let up = seeded.to_trimmed_bytes(&params, 28).unwrap();
    g.bench_function("top_seeded_encode_trimmed", |b| {
        b.iter(|| black_box(&seeded).to_trimmed_bytes(&params, 28).unwrap())
    });
    g.bench_function("top_seeded_decode_trimmed", |b| {
        b.iter(|| SeededCiphertext::from_trimmed_bytes(&params, black_box(&up)).unwrap())
    });
    g.finish();
}

// No plots: the machine has no system fonts for criterion's plotters backend.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = ckks, math, hoisting, wire
}
criterion_main!(benches);
