//! One generic function — one observer/feedback sample on a chain — run with
//! the four scalars: the fixed-point result stays within its analytic bound,
//! the ciphertext within the noise bound, `Bound` reproduces the clear value,
//! and `Bound` reports the depth each integrator consumes; products stay
//! unrelinearized, and a compact downlink keeps the value.

use flatcrypt::ckks::Params;
use flatcrypt::closed_loop::config::default_poles;
use flatcrypt::control::{ChainGains, Integrator, Secret, StepGains, chain_sample};
use flatcrypt::scalar::{
    Bound, Clear, Decryption, Domain, Encrypted, FreshEncryption, NoiseModel, Predicted, Quantized,
    Scalar,
};

const Z_HAT: [f64; 2] = [0.4, -0.2];
const Y: f64 = 0.5;
const Z_REF: [f64; 2] = [0.3, 0.95];
const V_REF: f64 = -0.3;

fn gains(integrator: Integrator) -> StepGains<f64> {
    let chain = ChainGains::from_poles(2, &default_poles(2)).unwrap();
    StepGains::design(&chain, 0.01, integrator).unwrap()
}

/// (ẑ⁺₀, ẑ⁺₁, v) for one sample, with encrypted gains when `secret`.
fn sample<D: Domain>(d: &mut D, integrator: Integrator, secret: bool) -> Vec<D::Value> {
    let mut e = |x: f64| d.encode(&[x]).unwrap();
    let z_hat = [e(Z_HAT[0]), e(Z_HAT[1])];
    let (y, z_ref, v_ref) = (e(Y), [e(Z_REF[0]), e(Z_REF[1])], e(V_REF));
    let plain = gains(integrator);
    let (next, v) = if secret {
        let g = plain.map(|&k| Secret(e(k)));
        chain_sample(&g, &z_hat, &y, &z_ref, &v_ref).unwrap()
    } else {
        chain_sample(&plain, &z_hat, &y, &z_ref, &v_ref).unwrap()
    };
    vec![next[0].clone(), next[1].clone(), v]
}

fn decode<D: Domain>(d: &mut D, values: &[D::Value]) -> Vec<f64> {
    values.iter().map(|v| d.decode(v).unwrap()[0]).collect()
}

#[test]
fn one_step_four_ways() {
    let params = Params::insecure_test(); // INSECURE: speed only
    for secret in [false, true] {
        let mut plain = Clear::default();
        let clear_values = sample(&mut plain, Integrator::Euler, secret);
        let clear = decode(&mut plain, &clear_values);

        let mut predicted =
            Predicted::new(NoiseModel::from_params(&params, FreshEncryption::SecretKey).unwrap());
        let bounds: Vec<Bound> = sample(&mut predicted, Integrator::Euler, secret);
        let mut encrypted = Encrypted::from_seed_insecure(&params, [9; 32], 1, &[]).unwrap();
        // Arithmetic against the worst-case bound: exact decryption (INSECURE).
        encrypted.set_decryption(Decryption::UnfloodedInsecure);
        let cts = sample(&mut encrypted, Integrator::Euler, secret);
        let decrypted = decode(&mut encrypted, &cts);

        let frac_bits = 20;
        let mut fixed_model = Predicted::new(NoiseModel::fixed_point(frac_bits).unwrap());
        let fixed_bounds = sample(&mut fixed_model, Integrator::Euler, secret);
        let mut quantized = Quantized::new(frac_bits);
        let fixed_values = sample(&mut quantized, Integrator::Euler, secret);
        let fixed = decode(&mut quantized, &fixed_values);

        for i in 0..3 {
            let b = &bounds[i];
            assert_eq!(
                b.nominal().unwrap(),
                clear[i],
                "Bound's nominal is the clear value"
            );
            let err = (decrypted[i] - clear[i]).abs();
            assert!(
                err <= b.error().unwrap(),
                "ciphertext error {err:e} > bound {:e}",
                b.error().unwrap()
            );
            assert_eq!(cts[i].level(), Some(b.level().unwrap()), "levels agree");
            let q_err = (fixed[i] - clear[i]).abs();
            let q_bound = fixed_bounds[i].error().unwrap();
            assert!(
                q_err <= q_bound,
                "fixed-point error {q_err:e} > bound {q_bound:e}"
            );
            assert!(err > 0.0, "encryption noise is visible");
        }
        assert!(fixed != clear, "quantization is visible");
    }
}

/// Lazy products: with encrypted gains every output of an Euler sample is
/// a tensor the cloud never relinearized nor rescaled (degree 2, top
/// level); a second product settles its factor once (one level).
#[test]
fn an_euler_sample_does_no_key_switch() {
    let params = Params::insecure_test(); // INSECURE: speed only
    let mut encrypted = Encrypted::from_seed_insecure(&params, [5; 32], 1, &[]).unwrap();
    encrypted.set_decryption(Decryption::UnfloodedInsecure);
    let out = sample(&mut encrypted, Integrator::Euler, true);
    for c in &out {
        let ct = c.ciphertext().unwrap();
        assert_eq!((ct.degree(), ct.level()), (2, params.max_level()));
    }
    let vv = out[2].clone() * &out[2];
    let ct = vv.ciphertext().unwrap();
    assert_eq!((ct.degree(), ct.level()), (2, params.max_level() - 1));
    let v = encrypted.decode(&out[2]).unwrap()[0];
    let v2 = encrypted.decode(&vv).unwrap()[0];
    assert!((v2 - v * v).abs() < 1e-5, "{v2} vs {}", v * v);
}

#[test]
fn bound_reports_the_depth_of_each_integrator() {
    let params = Params::new(flatcrypt::ckks::ParamsLiteral::for_depth(15, 8, 40)).unwrap();
    let model = NoiseModel::from_params(&params, FreshEncryption::SecretKey).unwrap();
    for (integrator, expected) in [
        (Integrator::Euler, 1),
        (Integrator::Heun, 2),
        (Integrator::Rk4, 4),
    ] {
        for secret in [false, true] {
            let mut d = Predicted::new(model.clone());
            let out = sample(&mut d, integrator, secret);
            let depth = out
                .iter()
                .map(|b| b.levels_needed().unwrap())
                .max()
                .unwrap();
            assert_eq!(depth, expected, "{integrator:?}, encrypted gains: {secret}");
            assert!(out.iter().all(|b| b.fault().is_none()));
        }
    }
}

/// A downlink compacted to the dry run's magnitude carries fewer limbs and
/// decrypts to the same value.
#[test]
fn a_compact_downlink_sends_fewer_bytes_for_the_same_value() {
    let params = Params::insecure_test(); // INSECURE: speed only
    let run = |compact: Option<f64>| {
        let mut d = Encrypted::from_seed_insecure(&params, [6; 32], 1, &[]).unwrap();
        d.set_decryption(Decryption::UnfloodedInsecure);
        let x = d.encode(&[0.75]).unwrap();
        let y = d.encode(&[-1.5]).unwrap();
        let xy = x * &y;
        if let Some(m) = compact {
            d.compact_downlink(m);
        }
        let before = d.traffic().down;
        let got = d.decode(&xy).unwrap()[0];
        (got, d.traffic().down - before)
    };
    let (full, full_bytes) = run(None);
    let (compact, compact_bytes) = run(Some(2.0));
    assert!((full + 1.125).abs() < 1e-6 && (compact + 1.125).abs() < 1e-6);
    assert!(
        compact_bytes < full_bytes,
        "{compact_bytes} vs {full_bytes}"
    );
}
