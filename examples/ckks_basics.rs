//! CKKS basics, one idea per paragraph (in the manner of SEAL's
//! 4_ckks_basics), printing the precision in bits of every step.
//! Run: `cargo run --release --example ckks_basics`.

use flatcrypt::ckks::*;
use std::sync::Arc;

fn bits(got: &[f64], want: &[f64]) -> f64 {
    let err = got
        .iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0f64, f64::max);
    -err.max(f64::MIN_POSITIVE).log2()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. Parameters. N = 2^14 gives 8192 real slots; three ciphertext primes
    //    (60, 40, 40 bits) allow two rescalings; one 60-bit special prime
    //    serves key switching; the scale is Δ = 2^40. Params::new checks the
    //    total log2(QP) against the HomomorphicEncryption.org table.
    let params = Params::paper();
    println!(
        "N = {}, slots = {}, log2(QP) = {:.1}, security = {} bits",
        params.n(),
        params.slots(),
        params.log_qp(),
        params.security_bits()
    );

    // 2. Keys. The plant keeps the secret key; the cloud gets the public
    //    relinearization key and the Galois keys for the rotations it needs.
    let mut keygen = KeyGenerator::new(&params)?;
    let sk = Arc::new(keygen.secret_key());
    let pk = keygen.public_key(&sk)?;
    let rlk = keygen.relin_key(&sk)?;
    let gk = keygen.galois_keys(&sk, &[1], false)?;
    let encoder = Encoder::new(&params);
    let mut encryptor = Encryptor::new(&params, &pk)?;
    let decryptor = Decryptor::new(&params, sk)?;
    let eval = Evaluator::new(&params, Some(rlk), gk)?;

    // 3. Encoding. A vector becomes a polynomial through the canonical
    //    embedding; rounding to integers at scale Δ costs ~2^-40 per slot.
    let n = params.slots();
    let x: Vec<f64> = (0..n).map(|i| (i as f64 / n as f64) * 2.0 - 1.0).collect();
    let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
    let top = params.max_level();
    let pt_x = encoder.encode(&x, top, params.default_scale())?;
    println!(
        "encode:                      {:5.1} bits",
        bits(&encoder.decode(&pt_x)?, &x)
    );

    // 4. Encryption adds RLWE noise; encrypting at Q·P and dividing by P
    //    keeps it near rounding size.
    let cx = encryptor.encrypt(&pt_x)?;
    let cy = encryptor.encrypt(&encoder.encode(&y, top, params.default_scale())?)?;
    println!(
        "encrypt:                     {:5.1} bits",
        bits(&decryptor.decrypt_decode(&cx)?, &x)
    );

    // 5. Addition is cheap and adds the noises.
    let sum: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a + b).collect();
    println!(
        "add:                         {:5.1} bits",
        bits(&decryptor.decrypt_decode(&eval.add(&cx, &cy)?)?, &sum)
    );

    // 6. Multiplication squares the scale; relinearization brings the
    //    result back to two components; rescaling divides by q_2 ≈ 2^40 and
    //    consumes a level. The scale is now Δ²/q_2 — tracked exactly.
    let cxy = eval.mul_relin_rescale(&cx, &cy)?;
    let prod: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a * b).collect();
    println!(
        "mul + relin + rescale:       {:5.1} bits (level {}, scale 2^{:.6})",
        bits(&decryptor.decrypt_decode(&cxy)?, &prod),
        cxy.level(),
        cxy.scale().log2()
    );

    // 7. Rotation moves slot i+1 into slot i (a Galois automorphism plus a
    //    key switch with the Galois key for step 1).
    let rot: Vec<f64> = (0..n).map(|i| x[(i + 1) % n]).collect();
    println!(
        "rotate by 1:                 {:5.1} bits",
        bits(&decryptor.decrypt_decode(&eval.rotate(&cx, 1)?)?, &rot)
    );

    // 8. Adding x·y (level 1, scale Δ²/q_2) to x (level 2, scale Δ): the
    //    evaluator multiplies x by the integer round(Δ²/q_2 · q_2/Δ) and
    //    rescales, so both operands meet at level 1 at the same scale up to
    //    2^-40 relative — no scale is overwritten by hand.
    let mixed = eval.add(&cxy, &cx)?;
    let want: Vec<f64> = prod.iter().zip(&x).map(|(a, b)| a + b).collect();
    println!(
        "exact-scale add across levels: {:3.1} bits (level {}, scale 2^{:.6})",
        bits(&decryptor.decrypt_decode(&mixed)?, &want),
        mixed.level(),
        mixed.scale().log2()
    );

    // 9. Errors are values, not panics: the last level cannot be rescaled.
    let last = eval.mul_relin_rescale(&mixed, &cx)?;
    println!(
        "one more rescale at level {}: {}",
        last.level(),
        eval.rescale(&last).unwrap_err()
    );
    Ok(())
}
