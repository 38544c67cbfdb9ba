//! The noise-budget tracker: nominal, depth, level and scale mirror the
//! circuit; errors follow the documented formulas; running out of levels is
//! a fault. Parameters here are small and INSECURE (noise prediction only).

mod common;

use std::sync::Arc;

use common::circuit::{circuit, inputs};
use flatcrypt::scalar::{
    Bound, CkksNoiseParams, FreshEncryption, NoiseModel, Scalar, Tightness, UNLIMITED_LEVEL,
};
use proptest::prelude::*;

const DELTA: f64 = 1099511627776.0; // 2^40

/// INSECURE toy chain: q₀ ≈ 2^60, `levels` primes ≈ 2^40 (within 2^-25 of Δ),
/// one special prime ≈ 2^61, `digits` relinearization digits of
/// ⌈(levels+1)/digits⌉ primes (the last one shorter).
fn params(n: usize, levels: usize, digits: usize) -> CkksNoiseParams {
    let mut moduli = vec![2f64.powi(60) - 93.0 * 2.0 * n as f64 + 1.0];
    moduli.extend((1..=levels).map(|i| DELTA + (i as f64) * 2.0 * n as f64 + 1.0));
    let alpha = (levels + 1).div_ceil(digits);
    let relin_digits = (0..levels + 1)
        .step_by(alpha)
        .map(|s| alpha.min(levels + 1 - s))
        .collect();
    CkksNoiseParams {
        ring_degree: n,
        sigma: 3.2,
        hamming_weight: None,
        moduli,
        special_moduli: vec![2f64.powi(61) - 1.0],
        relin_digits,
        scale: DELTA,
        tightness: Tightness::WorstCase,
        encryption: FreshEncryption::PublicKey,
    }
}

fn model(p: &CkksNoiseParams) -> Arc<NoiseModel> {
    Arc::new(NoiseModel::ckks(p).expect("valid toy parameters"))
}

fn fresh(m: &Arc<NoiseModel>, xs: &[f64]) -> Vec<Bound> {
    xs.iter().map(|&x| Bound::fresh_value(m, x)).collect()
}

fn exact_integer(m: &NoiseModel) -> impl Fn(f64) -> bool + '_ {
    move |c| m.is_exact_integer(c)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn bound_mirrors_the_circuit(c in circuit(4), xs in inputs()) {
        let m = model(&params(1 << 12, 5, 6));
        let clear: f64 = c.eval(&xs);
        let b = c.eval(&fresh(&m, &xs));
        prop_assert!(b.fault().is_none(), "unexpected fault {:?}", b.fault());
        let depth = c.depth(&exact_integer(&m), false);
        prop_assert_eq!(b.nominal().unwrap().to_bits(), clear.to_bits());
        prop_assert_eq!(b.depth().unwrap(), depth);
        // Lazy rescaling: the last product of a path keeps its level, and an
        // alignment of nearby scales may spend one (the exact level is
        // checked against ciphertexts in scalar_cipher.rs).
        let level = b.level().unwrap();
        prop_assert!(level + depth <= 6 && level + depth >= 5, "level {level}, depth {depth}");
        let eps = b.error().unwrap();
        prop_assert!(eps.is_finite() && eps >= 0.0);
        // |values| ≲ 10^4 here, ε ≲ ν·2^-20: far from useless.
        prop_assert!(eps <= 1e-4 * (1.0 + b.magnitude().unwrap()), "ε = {eps:e}");
        prop_assert!(b.magnitude().unwrap() >= clear.abs() * (1.0 - 1e-12));
        // Scales drift by Δ/q_ℓ per rescale, which is within 2^-20 here; a
        // pending product is at ≈ Δ².
        let ratio = b.scale().unwrap() / DELTA;
        prop_assert!((ratio - 1.0).abs() < 1e-5 || (ratio / DELTA - 1.0).abs() < 1e-5);
    }

    #[test]
    fn high_probability_is_tighter_than_worst_case(c in circuit(4), xs in inputs()) {
        let p = params(1 << 12, 5, 6);
        let worst = model(&p);
        let typical = model(&CkksNoiseParams { tightness: Tightness::HighProbability, ..p });
        let (w, t) = (c.eval(&fresh(&worst, &xs)), c.eval(&fresh(&typical, &xs)));
        prop_assert!(t.error().unwrap() <= w.error().unwrap());
        prop_assert!(t.error().unwrap() > 0.0 || w.error().unwrap() == 0.0);
    }

    #[test]
    fn fresh_bounds_cover_all_lanes(lanes in proptest::collection::vec(-5.0f64..5.0, 1..20)) {
        let m = model(&params(1 << 12, 2, 1));
        let b = Bound::fresh(&m, &lanes);
        prop_assert_eq!(b.nominal().unwrap(), lanes[0]);
        prop_assert!(lanes.iter().all(|x| x.abs() <= b.magnitude().unwrap()));
        prop_assert_eq!(b.level().unwrap(), 2);
        prop_assert_eq!(b.scale().unwrap(), DELTA);
    }
}

#[test]
fn fresh_and_product_errors_follow_the_documented_formulas() {
    let p = params(1 << 14, 3, 4);
    let m = model(&p);
    let (n, s, h) = (16384f64, 3.2, 16384f64);
    let b_clean = 8.0 * 2f64.sqrt() * s * n + 6.0 * s * n.sqrt() + 16.0 * s * (h * n).sqrt();
    let fresh_error = (b_clean + n / 2.0) / DELTA;
    let x = Bound::fresh_value(&m, 0.75);
    assert!((x.error().unwrap() / fresh_error - 1.0).abs() < 1e-12);
    assert!(
        (x.precision_bits().unwrap() - 19.54).abs() < 0.01,
        "{}",
        x.precision_bits().unwrap()
    );

    let y = Bound::fresh_value(&m, -0.5);
    let xy = x.clone() * &y;
    let e = fresh_error;
    // Lemma 1 and nothing else: the product is pending (not relinearized,
    // not rescaled), at Δ² and the top level.
    let product = 0.75 * e + 0.5 * e + e * e;
    assert!((xy.error().unwrap() / product - 1.0).abs() < 1e-12);
    assert_eq!(xy.scale().unwrap(), DELTA * DELTA);
    assert_eq!((xy.level().unwrap(), xy.depth().unwrap()), (3, 1));
    // Multiplied again, it is first relinearized and rescaled (fused).
    let q3 = p.moduli[3];
    let scale_out = DELTA * DELTA / q3;
    let b_scale = (n / 3.0).sqrt() * (3.0 + 8.0 * h.sqrt());
    // Four digits of α = 1 prime each: Σⱼ 16σN·qⱼ/P, P = special prime.
    let q_sum: f64 = p.moduli.iter().sum();
    let relin = 16.0 * s * n * q_sum / p.special_moduli[0] + b_scale;
    let settled = product + relin / (DELTA * DELTA) + b_scale / scale_out;
    // z comes down to the settled product's level and scale: one rescale.
    let z = Bound::fresh_value(&m, 2.0);
    let xyz = xy.clone() * &z;
    let ez = e + b_scale / scale_out;
    let expected = 0.375 * ez + 2.0 * settled + settled * ez;
    assert!((xyz.error().unwrap() / expected - 1.0).abs() < 1e-12);
    // z's converted scale Δ·K/q₃ is within 1/(2K) of scale_out.
    assert!((xyz.scale().unwrap() / (scale_out * scale_out) - 1.0).abs() < 1e-9);
    assert_eq!((xyz.level().unwrap(), xyz.depth().unwrap()), (2, 2));

    // x·0.3: encoded at the value's scale Δ (rounding ½/Δ plus the f64
    // rounding of 0.3·Δ), pending at Δ², the scale of a product.
    let xc = x.clone() * 0.3;
    let expected = 0.3 * e + (0.75 + e) * (0.5 / DELTA + 0.3 * f64::EPSILON);
    assert!((xc.error().unwrap() / expected - 1.0).abs() < 1e-12);
    assert_eq!(
        (xc.scale().unwrap(), xc.level().unwrap()),
        (DELTA * DELTA, 3)
    );
    // x·3: exact integer, no level.
    let x3 = x.clone() * 3.0;
    assert_eq!(x3.error().unwrap(), 3.0 * e);
    assert_eq!((x3.level().unwrap(), x3.depth().unwrap()), (3, 0));
    // x + 0.1: constant rounded at the scale.
    let xa = x + 0.1;
    assert!(((xa.error().unwrap() - e) * DELTA - 0.5).abs() < 1e-3);
}

#[test]
fn running_out_of_levels_is_a_fault() {
    let m = model(&params(1 << 12, 2, 3));
    let x = Bound::fresh_value(&m, 0.9);
    // x² is pending at level 2, x⁴ at level 1; x⁸ would be a product at
    // level 0, where Δ² does not fit q₀ ≈ 2^60.
    let x2 = x.clone() * &x;
    let x4 = x2.clone() * &x2;
    assert_eq!((x2.level().unwrap(), x4.level().unwrap()), (2, 1));
    let x8 = x4.clone() * &x4;
    let fault = x8.fault().expect("no room at level 0");
    assert_eq!(fault.op, "mul");
    assert!(fault.reason.contains("capacity"), "{}", fault.reason);
    assert_eq!((x4.clone() * 0.5).fault().map(|f| f.op), Some("mul_const"));
    assert!(
        (x4.clone() * -2.0).fault().is_none(),
        "integers need no level"
    );
    // The fault propagates.
    assert_eq!((x8 + 1.0).fault().map(|f| f.op), Some("mul"));
}

#[test]
fn sums_of_products_settle_once() {
    let m = model(&params(1 << 12, 3, 3));
    let v = fresh(&m, &[0.3, -0.7, 0.9, 0.2]);
    // With lazy products a dot and a sum of products are the same circuit:
    // one pending tensor, settled (one key switch) only when multiplied.
    let dot = Bound::dot(&[&v[0], &v[1]], &[&v[2], &v[3]]);
    let separate = v[0].clone() * &v[2] + v[1].clone() * &v[3];
    assert_eq!(dot, separate);
    assert_eq!((dot.depth().unwrap(), dot.level().unwrap()), (1, 3));
    let again = dot.clone() * &v[0];
    assert_eq!(again.level().unwrap(), 2);
    let expected = 0.3 * dot.error().unwrap() + dot.magnitude().unwrap() * v[0].error().unwrap();
    assert!(
        again.error().unwrap() > expected,
        "settling adds the key switch and rounding"
    );
    let dc = Bound::dot_const(&[0.5, 0.25], &[&v[0], &v[1]]);
    assert_eq!(dc, v[0].clone() * 0.5 + v[1].clone() * 0.25);
    assert_eq!(dc.level().unwrap(), 3);
}

#[test]
fn mismatched_operands_are_faults() {
    let p = params(1 << 12, 3, 4);
    let (a, b) = (
        model(&p),
        model(&CkksNoiseParams {
            scale: 2f64.powi(30),
            ..p.clone()
        }),
    );
    let x = Bound::fresh_value(&a, 1.0);
    let sum = x.clone() + Bound::fresh_value(&b, 1.0);
    assert_eq!(sum.fault().map(|f| f.op), Some("add"));
    let fixed = Arc::new(NoiseModel::fixed_point(20).unwrap());
    assert!(
        (x.clone() * Bound::fresh_value(&fixed, 1.0))
            .fault()
            .is_some()
    );
    // Δ = 2^44: a product is at 2^88, and adding a fresh value lifts it
    // by the exact integer 2^44 (as the engine does): no level, no noise.
    let big = model(&CkksNoiseParams {
        scale: 2f64.powi(44),
        ..p
    });
    let y = Bound::fresh_value(&big, 0.5);
    let yy = y.clone() * &y;
    let sum = yy.clone() + y.clone();
    assert!(sum.fault().is_none(), "{:?}", sum.fault());
    assert_eq!(sum.level().unwrap(), yy.level().unwrap());
    assert!(sum.error().unwrap() >= yy.error().unwrap() + y.error().unwrap());
    assert_eq!(sum.scale().unwrap(), yy.scale().unwrap());
}

#[test]
fn one_digit_needs_a_special_modulus_as_large_as_the_chain() {
    // α = 3 primes (≈ 2^140) over P ≈ 2^61: the key switch noise is huge,
    // and the next product could wrap: the bound says so.
    let few = model(&params(1 << 12, 2, 1));
    let many = model(&params(1 << 12, 2, 3));
    // The key switch happens when the square is multiplied again.
    let sq = |m: &Arc<NoiseModel>| {
        let x = Bound::fresh_value(m, 0.9);
        (x.clone() * &x) * &x
    };
    assert!(sq(&few).error().unwrap() > 1e3);
    assert!(sq(&many).error().unwrap() < 1e-3);
}

#[test]
fn bad_inputs_are_faults_not_panics() {
    let m = model(&params(1 << 12, 2, 1));
    assert!(Bound::fresh(&m, &[]).fault().is_some());
    assert!(Bound::fresh(&m, &[1.0, f64::NAN]).fault().is_some());
    let x = Bound::fresh_value(&m, 1.0);
    assert!((x.clone() * f64::INFINITY).fault().is_some());
    assert!((x.clone() + f64::NAN).fault().is_some());
    assert!(Bound::dot(&[&x], &[]).fault().is_some());
    // Magnitudes beyond the modulus would wrap: 2^100 · 2^40 > Q₂/2 ≈ 2^139.
    assert_eq!(
        Bound::fresh_value(&m, 2f64.powi(100)).fault().map(|f| f.op),
        Some("fresh")
    );
    let bad = CkksNoiseParams {
        ring_degree: 1000,
        ..params(1 << 12, 2, 1)
    };
    assert!(NoiseModel::ckks(&bad).is_err());
    for digits in [vec![4], vec![1, 1], vec![0, 3], vec![]] {
        let bad = CkksNoiseParams {
            relin_digits: digits,
            ..params(1 << 12, 2, 1)
        };
        assert!(NoiseModel::ckks(&bad).is_err());
    }
    assert!(NoiseModel::fixed_point(63).is_err());
}

#[test]
fn fixed_point_model_uses_the_per_op_quantization_rule() {
    let f = 16;
    let m = Arc::new(NoiseModel::fixed_point(f).unwrap());
    let u = 2f64.powi(-(f as i32) - 1);
    let (a, b) = (Bound::fresh_value(&m, 0.7), Bound::fresh_value(&m, -1.5));
    let p = a * &b;
    let expected = 0.7 * u + 1.5 * u + u * u + u;
    assert!((p.error().unwrap() / expected - 1.0).abs() < 1e-12);
    assert_eq!(p.level().unwrap(), UNLIMITED_LEVEL);
    assert_eq!(p.scale().unwrap(), 2f64.powi(f as i32));
}

/// Uneven relinearization digits (as `ckks::Params` makes them): each digit
/// j of αⱼ primes costs 16σN·αⱼ·Qⱼ/P, and a lower level truncates the digits.
#[test]
fn uneven_relinearization_digits_are_charged_digit_by_digit() {
    let p = CkksNoiseParams {
        relin_digits: vec![1, 2],
        ..params(1 << 12, 2, 3)
    };
    let m = model(&p);
    let (n, s) = (4096f64, 3.2);
    let b_scale = (n / 3.0).sqrt() * (3.0 + 8.0 * n.sqrt());
    let (q, big_p) = (&p.moduli, p.special_moduli[0]);
    let per = 16.0 * s * n / big_p;
    let top = per * (q[0] + 2.0 * q[1] * q[2]) + b_scale;
    let one = per * (q[0] + q[1]) + b_scale;
    assert!((m.relinearize_noise(2) / top - 1.0).abs() < 1e-12);
    assert!((m.relinearize_noise(1) / one - 1.0).abs() < 1e-12);
    // The engine's paper parameters: digits {q0}, {q1, q2}.
    let paper = flatcrypt::ckks::Params::paper();
    assert_eq!(paper.relin_digit_primes(), vec![1, 2]);
    let pm = NoiseModel::from_params(&paper, FreshEncryption::PublicKey).unwrap();
    let q: Vec<f64> = paper.q().iter().map(|&x| x as f64).collect();
    let (n, big_p) = (16384f64, paper.special_primes()[0] as f64);
    let b_scale = (n / 3.0).sqrt() * (3.0 + 8.0 * n.sqrt());
    let want = 16.0 * s * n * (q[0] + 2.0 * q[1] * q[2]) / big_p + b_scale;
    assert!((pm.relinearize_noise(2) / want - 1.0).abs() < 1e-12);
    // Still far below the rescale rounding at the product's scale Δ².
    let delta = paper.default_scale();
    assert!(pm.relinearize_noise(2) / (delta * delta) < 1e-3 * b_scale / delta);
}
