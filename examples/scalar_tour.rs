//! One observer step, four scalars: a tour of the generic code path, one
//! idea per paragraph (in the manner of SEAL's examples).
//! Run: `cargo run --release --example scalar_tour`.

use flatcrypt::ckks::Params;
use flatcrypt::closed_loop::config::default_poles;
use flatcrypt::control::{ChainGains, Integrator, Secret, StepGains, chain_sample};
use flatcrypt::scalar::{
    Bound, Clear, Decryption, Domain, DomainError, Encrypted, FreshEncryption, NoiseModel,
    Predicted, Quantized, Scalar,
};
use std::error::Error;

/// What the plant sends for one chain and one sample: the estimate ẑ, the
/// measurement y, the reference z_ref and v_ref (the unit circle at t = 0.3).
struct Uplink {
    z_hat: [f64; 2],
    y: f64,
    z_ref: [f64; 2],
    v_ref: f64,
}

/// The one generic step: encode the uplink in `domain`, run the cloud's
/// `chain_sample` (observer (14) with the feedback (15) inside, one Euler
/// step), and return (ẑ⁺₀, ẑ⁺₁, v) as values of the domain's scalar.
/// `gains` are plain constants here; see `with_secret_gains` for the other case.
fn cloud_step<D: Domain>(
    domain: &mut D,
    gains: &StepGains<f64>,
    up: &Uplink,
) -> Result<Vec<D::Value>, Box<dyn Error>> {
    let mut enc = |x: f64| domain.encode(&[x]);
    let z_hat = [enc(up.z_hat[0])?, enc(up.z_hat[1])?];
    let y = enc(up.y)?;
    let z_ref = [enc(up.z_ref[0])?, enc(up.z_ref[1])?];
    let v_ref = enc(up.v_ref)?;
    let (next, v) = chain_sample(gains, &z_hat, &y, &z_ref, &v_ref)?;
    Ok(vec![next[0].clone(), next[1].clone(), v])
}

/// The same step with the gains sent as values of the scalar (encrypted,
/// as in the paper): the cloud then multiplies ciphertext by ciphertext.
fn with_secret_gains<D: Domain>(
    domain: &mut D,
    gains: &StepGains<f64>,
    up: &Uplink,
) -> Result<Vec<D::Value>, Box<dyn Error>> {
    let mut failed: Option<DomainError> = None;
    let secret = gains.map(|&k| {
        Secret(domain.encode(&[k]).unwrap_or_else(|e| {
            let fault = flatcrypt::scalar::Fault::new("encode gain", e.to_string());
            failed.get_or_insert(e);
            D::Value::from_fault(fault)
        }))
    });
    if let Some(e) = failed {
        return Err(e.into());
    }
    let mut enc = |x: f64| domain.encode(&[x]);
    let z_hat = [enc(up.z_hat[0])?, enc(up.z_hat[1])?];
    let y = enc(up.y)?;
    let z_ref = [enc(up.z_ref[0])?, enc(up.z_ref[1])?];
    let v_ref = enc(up.v_ref)?;
    let (next, v) = chain_sample(&secret, &z_hat, &y, &z_ref, &v_ref)?;
    Ok(vec![next[0].clone(), next[1].clone(), v])
}

/// The decoded lanes of every output.
fn decode<D: Domain>(domain: &mut D, values: &[D::Value]) -> Result<Vec<f64>, DomainError> {
    values
        .iter()
        .map(|x| domain.decode(x).map(|lanes| lanes[0]))
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn max_bound(bounds: &[Bound]) -> Result<f64, flatcrypt::scalar::Fault> {
    bounds.iter().try_fold(0.0f64, |m, b| Ok(m.max(b.error()?)))
}

fn show(label: &str, values: &[f64]) {
    println!(
        "{label:<28} ẑ⁺ = ({:+.12}, {:+.12}), v = {:+.12}",
        values[0], values[1], values[2]
    );
}

fn main() -> Result<(), Box<dyn Error>> {
    // 1. The circuit. One chain of order 2 (the unicycle's x axis) with the
    //    paper's poles: feedback (−1, −3) gives K = (3, 4), observer (−4, −6)
    //    gives L = (10, 24). StepGains folds the period T = 10 ms into them
    //    (T·K, T·L), so the cloud never multiplies a gain by a step constant.
    let gains = ChainGains::from_poles(2, &default_poles(2))?;
    let step = StepGains::design(&gains, 0.01, Integrator::Euler)?;
    println!("K = {:?}, L = {:?}, T = {} s", gains.k, gains.l, step.step);
    let t = 0.3f64;
    let up = Uplink {
        z_hat: [0.5, 0.1],
        y: 0.52,
        z_ref: [t.sin(), t.cos()],
        v_ref: -t.sin(),
    };

    // 2. f64: the clear reference. `Clear` is the identity domain; the step
    //    is the mathematics, `v = v_ref − K (ẑ − z_ref)` and one Euler step
    //    of ż̂ = A ẑ + B v + L (y − ẑ₀), nothing more.
    let mut identity = Clear::default();
    let clear_values = cloud_step(&mut identity, &step, &up)?;
    let clear = decode(&mut identity, &clear_values)?;
    show("f64", &clear);

    // 3. Fixed: the same code on 24-bit fixed point, what an integer-based
    //    scheme would compute. Every quantization and product rounds to
    //    nearest (≤ 2^-25); overflow would be a Fault, never a wrap.
    let frac_bits = 24;
    let mut quantized = Quantized::new(frac_bits);
    let fixed_values = cloud_step(&mut quantized, &step, &up)?;
    let fixed = decode(&mut quantized, &fixed_values)?;
    show("Fixed (24 fractional bits)", &fixed);

    // 4. Bound, fixed-point model: the same code once more, now on noise
    //    bounds. Fixed point is an endless modulus chain whose every "prime"
    //    is the quantum 2^-24, so one mechanism predicts its error too.
    let mut fixed_model = Predicted::new(NoiseModel::fixed_point(frac_bits)?);
    let fixed_bound = max_bound(&cloud_step(&mut fixed_model, &step, &up)?)?;
    println!(
        "  |Fixed − f64| = {:.2e}, predicted ≤ {:.2e}",
        max_diff(&fixed, &clear),
        fixed_bound
    );

    // 5. Cipher: the same code on CKKS ciphertexts, at the paper's
    //    parameters (N = 2^14, q = 60 + 40 + 40 bits, Δ = 2^40, 128-bit
    //    secure). `Encrypted` is the plant: it holds the secret key, encrypts
    //    one value per ciphertext (broadcast to all slots) and decrypts. The
    //    ciphertexts it hands out are bound to the cloud's Evaluator, which
    //    holds the relinearization key only. Seeded keys: reproducible, and
    //    for that reason INSECURE; use `Encrypted::generate` for real data.
    let params = Params::paper();
    let mut plant = Encrypted::from_seed_insecure(&params, [7; 32], 1, &[])?;
    // Exact decryption, to compare with the other arithmetics: INSECURE
    // once the result is revealed (docs/security.md).
    plant.set_decryption(Decryption::UnfloodedInsecure);
    let cipher_values = cloud_step(&mut plant, &step, &up)?;
    let levels: Vec<_> = cipher_values.iter().map(|c| c.level()).collect();
    let cipher = decode(&mut plant, &cipher_values)?;
    show("Cipher (CKKS)", &cipher);
    println!(
        "  levels left {levels:?} of {}: T·L and T are encoded constants, their products\n  \
         left pending at scale Δ² (rescaled only if multiplied again); K = (3, 4) are small\n  \
         integers, multiplied exactly",
        params.max_level()
    );

    // 6. Bound, CKKS model: before encrypting anything, the dry run predicts
    //    the error, level and scale of every output under the worst-case
    //    constants of the same parameters (symmetric fresh encryption, as the
    //    plant does). The actual error of step 5 must stay below it.
    let model = NoiseModel::from_params(&params, FreshEncryption::SecretKey)?;
    let mut dry = Predicted::new(model);
    let bounds = cloud_step(&mut dry, &step, &up)?;
    let predicted = max_bound(&bounds)?;
    let actual = max_diff(&cipher, &clear);
    println!(
        "Bound (CKKS model)           depth {}, level {}, scale 2^{:.6}",
        bounds[0].depth()?,
        bounds[0].level()?,
        bounds[0].scale()?.log2()
    );
    println!(
        "  |Cipher − f64| = {actual:.2e} ({:.1} bits), predicted ≤ {predicted:.2e} ({:.1} bits)",
        -actual.log2(),
        -predicted.log2()
    );
    assert!(actual <= predicted, "the bound must hold");

    // 7. The scale policy, visible in the Bound: a constant is encoded at the
    //    ciphertext's own scale s, so c·x lands at s², exactly where a
    //    ciphertext product x·y of two values at s lands, and a value not
    //    multiplied meets them by an exact integer lift. Each level keeps one
    //    scale per kind. The Cipher's recorded scale agrees with the
    //    prediction.
    let real_scale = cipher_values[0].ciphertext()?.scale();
    println!(
        "  scale of ẑ⁺₀: Cipher 2^{:.9}, Bound 2^{:.9}",
        real_scale.log2(),
        bounds[0].scale()?.log2()
    );

    // 8. Encrypted gains (the paper's setting): the same step, with K and L
    //    sent as ciphertexts. Products become ciphertext × ciphertext tensors,
    //    still pending when the plant decrypts them: no relinearization.
    let secret_values = with_secret_gains(&mut plant, &step, &up)?;
    let secret = decode(&mut plant, &secret_values)?;
    let secret_bound = max_bound(&with_secret_gains(&mut dry, &step, &up)?)?;
    println!(
        "Cipher, encrypted gains      |Cipher − f64| = {:.2e}, predicted ≤ {secret_bound:.2e}, levels left {:?}",
        max_diff(&secret, &clear),
        secret_values.iter().map(|c| c.level()).collect::<Vec<_>>()
    );

    // 9. Faults instead of panics. The chain has two levels; each squaring
    //    settles the previous product (one level), so the third finds no
    //    room for a product at scale Δ² in q₀. The value
    //    carries the fault (later operations pass it on), and decoding
    //    reports the operation that failed. This is why the plant refreshes
    //    ẑ every sample: without it the recursion would run out of levels.
    let mut x = cipher_values[2].clone();
    for _ in 0..3 {
        x = x.clone() * &x;
    }
    match plant.decode(&x) {
        Ok(_) => println!("unexpected: three squarings fit"),
        Err(e) => println!("three more squarings: {e}"),
    }
    Ok(())
}
