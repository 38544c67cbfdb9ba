//! A plain, single-threaded benchmark of the core operations, for
//! `flatcrypt bench ckks` (the criterion benches in benches/ckks.rs measure
//! the same operations more carefully).

use super::{Decryptor, Encoder, Encryptor, Evaluator, KeyGenerator, Params, SymmetricEncryptor};
use std::sync::Arc;
use std::time::Instant;

/// One timed operation.
type Op<'a> = Box<dyn FnMut() + 'a>;

/// The operations [`run`] times, in its order.
pub const OPERATIONS: [&str; 9] = [
    "encode",
    "encrypt_pk",
    "encrypt_seeded",
    "decrypt",
    "add",
    "mul_plain",
    "mul_relin_rescale",
    "rotate",
    "rescale",
];

fn median_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up
    let mut t: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Median milliseconds of `reps` runs of: encode, encrypt_pk, encrypt_seeded,
/// decrypt, add, mul_plain, mul_relin_rescale, rotate, rescale — at the top
/// level of `params`, or only the operation named `only` (for profiling one
/// operation). Keys come from a fixed seed (timing only, insecure).
pub fn run(
    params: &Params,
    reps: usize,
    only: Option<&str>,
) -> Result<Vec<(&'static str, f64)>, super::CkksError> {
    let mut kg = KeyGenerator::from_seed_insecure(params, [42; 32]);
    let sk = Arc::new(kg.secret_key());
    let pk = kg.public_key(&sk)?;
    let rlk = kg.relin_key(&sk)?;
    let gk = kg.galois_keys(&sk, &[1], false)?;
    let enc = Encoder::new(params);
    let mut pke = Encryptor::from_seed_insecure(params, &pk, [1; 32])?;
    let mut ske = SymmetricEncryptor::from_seed_insecure(params, sk.clone(), [2; 32])?;
    let dec = Decryptor::from_seed_insecure(params, sk, [3; 32])?;
    let ev = Evaluator::new(params, Some(rlk), gk)?;
    let (l, s) = (params.max_level(), params.default_scale());
    let values: Vec<f64> = (0..params.slots())
        .map(|i| ((i % 17) as f64 - 8.0) / 8.0)
        .collect();
    let pt = enc.encode(&values, l, s)?;
    let ct = pke.encrypt(&pt)?;
    let ct_mul = ev.mul(&ct, &ct)?;
    // The closures re-run operations that already succeeded once above on
    // the same inputs, so their results can be ignored.
    let mut ops: Vec<(&'static str, Op<'_>)> = vec![
        ("encode", Box::new(|| drop(enc.encode(&values, l, s)))),
        ("encrypt_pk", Box::new(|| drop(pke.encrypt(&pt)))),
        ("encrypt_seeded", Box::new(|| drop(ske.encrypt_seeded(&pt)))),
        ("decrypt", Box::new(|| drop(dec.decrypt_decode(&ct)))),
        ("add", Box::new(|| drop(ev.add(&ct, &ct)))),
        ("mul_plain", Box::new(|| drop(ev.mul_plain(&ct, &pt)))),
        (
            "mul_relin_rescale",
            Box::new(|| drop(ev.mul_relin_rescale(&ct, &ct))),
        ),
        ("rotate", Box::new(|| drop(ev.rotate(&ct, 1)))),
        ("rescale", Box::new(|| drop(ev.rescale(&ct_mul)))),
    ];
    debug_assert!(ops.iter().map(|(k, _)| *k).eq(OPERATIONS));
    Ok(ops
        .iter_mut()
        .filter(|(k, _)| only.is_none_or(|name| name == *k))
        .map(|(k, f)| (*k, median_ms(reps, f)))
        .collect())
}
