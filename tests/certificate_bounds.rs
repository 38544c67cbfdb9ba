//! Continuous-time certificate: the unicycle's A_e, P, δ from (22)–(25),
//! the radius of (28) and its scaling, and why the factor 2 is needed.

use flatcrypt::control::certificate::{
    CertError, CertificateInput, Disturbance, PaperConstants, certify, lyapunov_bound,
};

/// The paper's unicycle: chains (2,2), feedback poles (−1,−3), observer poles (−4,−6).
fn unicycle(delta: f64) -> CertificateInput {
    CertificateInput {
        orders: vec![2, 2],
        feedback_gains: vec![vec![3.0, 4.0], vec![3.0, 4.0]],
        observer_gains: vec![vec![10.0, 24.0], vec![10.0, 24.0]],
        disturbance: Disturbance::Direct { delta },
        lambda: 0.5,
        initial_error: 3.0,
        sampled: None,
    }
}

#[test]
fn unicycle_error_matrix_has_the_designed_poles() {
    let c = certify(&unicycle(1e-9)).unwrap();
    let mut re: Vec<f64> = c.eigenvalues.iter().map(|e| e.0).collect();
    re.sort_by(f64::total_cmp);
    let expected = [-6.0, -6.0, -4.0, -4.0, -3.0, -3.0, -1.0, -1.0];
    for (got, want) in re.iter().zip(expected) {
        assert!((got - want).abs() < 1e-6, "{re:?}");
    }
    assert!(c.eigenvalues.iter().all(|e| e.1.abs() < 1e-6));
    // Block structure of A_e for e = (z − z_ref, z − ẑ).
    assert_eq!(c.a_e[1][0..4], [-3.0, -4.0, 0.0, 0.0]);
    assert_eq!(c.a_e[1][4..8], [3.0, 4.0, 0.0, 0.0]);
    assert_eq!(c.a_e[4][4..6], [-10.0, 1.0]);
    assert_eq!(c.a_e[5][4..6], [-24.0, 0.0]);
    assert!(c.a_e[4..8].iter().all(|r| r[0..4] == [0.0; 4]));
    assert!(c.lyapunov_residual < 1e-10);
    assert!(c.lambda_min > 0.0 && c.lambda_max > c.lambda_min);
    // P symmetric.
    for i in 0..8 {
        for j in 0..8 {
            assert_eq!(c.p[i][j], c.p[j][i]);
        }
    }
    // docs/certificate.md §6: λ_P⁻ = 5.081e-2, λ_P⁺ = 3.111; at δ = 1e-9 the
    // radius is 9.74e-8 (the paper's literal 4.87e-8, the infimum 4.87e-8),
    // the convolution radius 3.08e-9.
    let near = |got: f64, printed: f64, digits: i32| {
        let unit = 10f64.powi(printed.log10().floor() as i32 - digits + 1);
        assert!(
            (got - printed).abs() <= 0.5 * unit,
            "{got:e} vs {printed:e}"
        );
    };
    near(c.lambda_min, 5.081e-2, 4);
    near(c.lambda_max, 3.111, 4);
    near(c.radius_continuous, 9.74e-8, 3);
    near(c.continuous.radius_paper_literal, 4.87e-8, 3);
    near(c.continuous.radius_infimum, 4.87e-8, 3);
    near(c.radius_continuous_convolution, 3.08e-9, 3);
    // The printout carries the numbers, every eigenvalue and the list of
    // assumptions; the JSON carries the same numbers back.
    let text = c.to_text();
    for line in [
        format!("radius (Khalil)            {:.6e}", c.radius_continuous),
        format!(
            "radius (convolution)       {:.6e}",
            c.radius_continuous_convolution
        ),
        format!("lambda_min = {:.6e}", c.lambda_min),
        "-6.000000 ".to_string(),
        "the paper's (28) omits the factor 2".to_string(),
    ] {
        assert!(text.contains(&line), "the printout lacks {line:?}:\n{text}");
    }
    let json: serde_json::Value = serde_json::to_value(&c).unwrap();
    assert_eq!(
        json["radius_continuous"].as_f64(),
        Some(c.radius_continuous)
    );
    assert_eq!(json["eigenvalues"].as_array().map(Vec::len), Some(8));
}

#[test]
fn radius_is_linear_in_delta() {
    let a = certify(&unicycle(1e-9)).unwrap();
    let b = certify(&unicycle(2e-9)).unwrap();
    let rel = |x: f64, y: f64| (x - y).abs() / y;
    assert!(rel(b.radius_continuous, 2.0 * a.radius_continuous) < 1e-12);
    assert!(
        rel(
            b.radius_continuous_convolution,
            2.0 * a.radius_continuous_convolution
        ) < 1e-12
    );
    // The convolution radius is never above the Lyapunov infimum (both bound the same thing,
    // the convolution one without conservatism) and never below the scalar floor δ/|λ_max(A_e)|.
    assert!(a.radius_continuous_convolution <= a.continuous.radius_infimum);
    assert!(a.radius_continuous_convolution >= 1e-9 / 6.0);
    // Entering a twice-larger ball from the same start takes ln 2 / rate less time.
    let dt = a.time_to_enter_continuous - b.time_to_enter_continuous;
    assert!((dt - 2f64.ln() / a.continuous.rate).abs() < 1e-9);
}

#[test]
fn lambda_trades_radius_for_rate() {
    let c = certify(&unicycle(1e-9)).unwrap();
    let lo = lyapunov_bound(c.lambda_min, c.lambda_max, 1e-9, 0.2, 3.0).unwrap();
    let hi = lyapunov_bound(c.lambda_min, c.lambda_max, 1e-9, 0.8, 3.0).unwrap();
    assert!(hi.radius < lo.radius && hi.rate < lo.rate);
    assert!((hi.radius_infimum - lo.radius_infimum).abs() < 1e-24);
    for bad in [0.0, 1.0, -0.5, f64::NAN] {
        assert!(matches!(
            lyapunov_bound(1.0, 2.0, 1e-9, bad, 1.0),
            Err(CertError::InvalidParameter { what: "lambda", .. })
        ));
    }
}

#[test]
fn paper_literal_radius_is_violated_by_a_scalar_system() {
    // ẋ = −x + δ (constant worst-case disturbance) settles at x = δ.
    // −2P = −1 → P = 1/2. Khalil's radius must be ≥ δ for every λ; the paper's
    // printed radius (no factor 2) is below δ for λ > 1/2.
    let delta = 1.0;
    let (mut x, h) = (0.0f64, 1e-3);
    for _ in 0..20_000 {
        x += h * (-x + delta);
    }
    assert!((x - delta).abs() < 1e-6);
    for lambda in [0.1, 0.5, 0.9, 0.99] {
        let b = lyapunov_bound(0.5, 0.5, delta, lambda, 0.0).unwrap();
        assert!(b.radius >= x - 1e-9, "lambda {lambda}: {} < {x}", b.radius);
    }
    let b = lyapunov_bound(0.5, 0.5, delta, 0.9, 0.0).unwrap();
    assert!(b.radius_paper_literal < x);
}

#[test]
fn paper_constants_follow_22_to_25() {
    let mut input = unicycle(0.0);
    input.disturbance = Disturbance::Paper(PaperConstants {
        eps_nq: 1e-10,
        eps_ckks: 1e-9,
        zhat_inf: 5.0,
        k_max: None,
        l_max: None,
        n: None,
        m: None,
        p: None,
    });
    let c = certify(&input).unwrap();
    let b = c.delta_breakdown.clone().unwrap();
    let (n, m, p, s2) = (4.0f64, 2.0f64, 2.0f64, 2f64.sqrt());
    let alpha1 = n * m.sqrt() * (4.0 * s2 + m.sqrt() * 5.0) + m.sqrt();
    let alpha2 = alpha1 + p * n.sqrt() * (24.0 * s2 + n.sqrt() * 5.0) + n.sqrt();
    assert!((b.alpha1 - alpha1).abs() < 1e-12 && (b.alpha2 - alpha2).abs() < 1e-12);
    assert!((b.beta1 - 8f64.sqrt()).abs() < 1e-12);
    assert!((b.beta2 - 2.0 * 8f64.sqrt()).abs() < 1e-12);
    let d1 = alpha1 * 1e-10 + 8f64.sqrt() * 1e-9;
    let d2 = alpha2 * 1e-10 + 2.0 * 8f64.sqrt() * 1e-9;
    assert!((c.delta - d1.hypot(d2)).abs() < 1e-20);
}

#[test]
fn bad_inputs_are_structured_errors() {
    let mut i = unicycle(1e-9);
    i.feedback_gains[1].pop();
    assert!(matches!(
        certify(&i),
        Err(CertError::GainLength { chain: 1, .. })
    ));
    let mut i = unicycle(1e-9);
    i.observer_gains[0][0] = -10.0; // A − LC no longer Hurwitz
    assert!(matches!(
        certify(&i),
        Err(CertError::Lyapunov { stage: "A_e", .. })
    ));
    let mut i = unicycle(1e-9);
    i.orders = vec![2, 0];
    assert!(matches!(
        certify(&i),
        Err(CertError::GainLength { .. }) | Err(CertError::ZeroOrder { .. })
    ));
    let mut i = unicycle(f64::NAN);
    assert!(matches!(
        certify(&i),
        Err(CertError::InvalidParameter { what: "delta", .. })
    ));
    i = unicycle(1e-9);
    i.orders = vec![5, 5];
    i.feedback_gains = vec![vec![1.0; 5]; 2];
    i.observer_gains = vec![vec![1.0; 5]; 2];
    assert!(matches!(
        certify(&i),
        Err(CertError::TooLarge { error_dim: 20, .. })
    ));
    i = unicycle(1e-9);
    i.feedback_gains[0][1] = f64::INFINITY;
    assert!(matches!(certify(&i), Err(CertError::NonFinite { .. })));
}

#[test]
fn certificate_round_trips_input_json() {
    let json = r#"{"orders":[2,2],"feedback_gains":[[3,4],[3,4]],"observer_gains":[[10,24],[10,24]],
        "disturbance":{"kind":"direct","delta":1e-9},"initial_error":1.0,
        "sampled":{"period":0.01,"integrator":"rk4","noise":{"kind":"channels","v":1e-9,"z":1e-9,"y":1e-9}}}"#;
    let input: CertificateInput = serde_json::from_str(json).unwrap();
    assert_eq!(input.lambda, 0.5);
    let c = certify(&input).unwrap();
    let v: serde_json::Value = serde_json::to_value(&c).unwrap();
    assert!(v["radius_sampled"].as_f64().unwrap() > 0.0);
    assert_eq!(v["a_e"].as_array().unwrap().len(), 8);
}

#[test]
fn a_loop_mismatch_adds_to_the_radius_and_a_strong_one_is_refused() {
    let json = r#"{"orders":[2,2],"feedback_gains":[[3,4],[3,4]],"observer_gains":[[10,24],[10,24]],
        "disturbance":{"kind":"direct","delta":1e-9},"initial_error":0.0,
        "sampled":{"period":0.01,"integrator":"euler","noise":{"kind":"channels","v":1e-9,"z":1e-9,"y":1e-9}}}"#;
    let mut input: CertificateInput = serde_json::from_str(json).unwrap();
    let with = |scale: f64| {
        // The heading's kind of term: the estimated velocity moves the
        // realized velocity, by `scale` per sample.
        let mut d = vec![vec![0.0; 8]; 4];
        d[1][5] = scale;
        d[3][7] = scale;
        flatcrypt::control::certificate::LoopMismatch {
            state: vec![d; 300],
            input_noise: vec![vec![vec![0.0; 2]; 4]; 300],
        }
    };
    let model = certify(&input).unwrap().radius_sampled.unwrap();
    let s = input.sampled.as_mut().unwrap();
    s.mismatch = Some(with(0.0));
    let c = certify(&input).unwrap();
    assert_eq!(c.radius_loop, Some(model), "no mismatch, no extra radius");
    input.sampled.as_mut().unwrap().mismatch = Some(with(0.01));
    let c = certify(&input).unwrap();
    let m = c.sampled.as_ref().unwrap().loop_mismatch.unwrap();
    assert!(m.loop_gain > 0.0 && m.loop_gain < 1.0);
    assert!(c.radius_loop.unwrap() > model);
    // A mismatch as strong as the feedback itself is not certified.
    input.sampled.as_mut().unwrap().mismatch = Some(with(0.5));
    assert!(matches!(certify(&input), Err(CertError::LoopGain { .. })));
    // The mismatch needs to know which bound is the v channel's.
    let s = input.sampled.as_mut().unwrap();
    s.mismatch = Some(with(0.01));
    s.noise = flatcrypt::control::certificate::SampledNoise::Direct {
        delta: 1e-9,
        gain: None,
    };
    assert!(matches!(
        certify(&input),
        Err(CertError::MismatchNeedsChannels)
    ));
}
