//! report.json layout, the comparison helpers and latency percentiles.

use flatcrypt::closed_loop::output::latency::{Histogram, LatencyMs, percentile_sorted};
use flatcrypt::closed_loop::output::record::Recording;
use flatcrypt::closed_loop::output::report::{
    BytesByKind, BytesPerStep, DeviationCheck, ErrorBound, ParamsReport, Report, ReportError,
    final_tracking_error, max_abs_state_diff, tracking_pairs,
};
use std::collections::BTreeMap;
use std::time::Duration;

fn two_modes() -> Recording {
    let mut rec = Recording::new(["x", "y", "theta"], ["x_ref", "y_ref"], ["u"]).unwrap();
    for k in 0..5 {
        let t = k as f64 * 0.1;
        rec.push("clear", t, &[t, 1.0, 0.0], &[t, 1.0], &[0.0])
            .unwrap();
        let dx = if k == 2 { -3e-4 } else { 1e-4 };
        rec.push(
            "encrypted",
            t,
            &[t + dx, 1.0 + 1e-6, 0.0],
            &[t, 1.0],
            &[0.0],
        )
        .unwrap();
    }
    rec
}

#[test]
fn max_abs_diff_per_state() {
    let rec = two_modes();
    let d = max_abs_state_diff(&rec, "encrypted", "clear").unwrap();
    assert!((d["x"] - 3e-4).abs() < 1e-15, "{d:?}");
    assert!((d["y"] - 1e-6).abs() < 1e-15);
    assert_eq!(d["theta"], 0.0);
    assert!(matches!(
        max_abs_state_diff(&rec, "quantized", "clear"),
        Err(ReportError::Record(_))
    ));
}

#[test]
fn nan_difference_is_not_hidden() {
    let mut rec = two_modes();
    rec.push("clear", 0.5, &[0.0; 3], &[0.0; 2], &[0.0])
        .unwrap();
    rec.push("encrypted", 0.5, &[f64::NAN, 0.0, 0.0], &[0.0; 2], &[0.0])
        .unwrap();
    let d = max_abs_state_diff(&rec, "encrypted", "clear").unwrap();
    assert!(d["x"].is_nan());
}

#[test]
fn mismatched_times_are_an_error() {
    let mut rec = Recording::new(["x"], Vec::<String>::new(), Vec::<String>::new()).unwrap();
    rec.push("a", 0.0, &[0.0], &[], &[]).unwrap();
    rec.push("b", 0.5, &[0.0], &[], &[]).unwrap();
    assert!(matches!(
        max_abs_state_diff(&rec, "a", "b"),
        Err(ReportError::TimeMismatch { index: 0, .. })
    ));
}

#[test]
fn final_tracking_error_uses_last_sample() {
    let rec = two_modes();
    let pairs = tracking_pairs(&rec);
    assert_eq!(pairs, vec![("x", "x_ref"), ("y", "y_ref")]);
    let e = final_tracking_error(&rec, "encrypted", &pairs).unwrap();
    let expected = (1e-4f64 * 1e-4 + 1e-6 * 1e-6).sqrt();
    assert!((e - expected).abs() < 1e-15, "{e}");
    assert_eq!(final_tracking_error(&rec, "clear", &pairs).unwrap(), 0.0);
}

#[test]
fn report_json_has_the_agreed_keys_and_round_trips() {
    let rec = two_modes();
    let report = Report {
        system: "unicycle".into(),
        params: ParamsReport {
            log_n: 14,
            moduli_bits: vec![60, 40, 40],
            special_bits: vec![60],
            log_scale: 40,
            security_bits: 128,
        },
        depth_per_step: 2,
        steps: 5,
        period: 0.1,
        latency_ms: Some(LatencyMs {
            p50: 12.5,
            p99: 20.0,
        }),
        bytes_per_step: Some(BytesPerStep {
            up: 1000,
            down: 2000,
            by_kind: BytesByKind {
                reference: 0,
                sample: 1000,
                reply: 2000,
            },
        }),
        max_abs_encrypted_minus_clear: max_abs_state_diff(&rec, "encrypted", "clear").unwrap(),
        max_abs_quantized_minus_clear: BTreeMap::new(),
        predicted_error_bound: Some(ErrorBound::Uniform(1e-3)),
        decryption: None,
        final_tracking_error: [("clear".to_string(), 0.0)].into(),
        commands: None,
        network: None,
        fleet: None,
        deviation_check: Some(DeviationCheck::of(&rec, "encrypted", "clear", 1.0).unwrap()),
        certificate: None,
    };
    let value = serde_json::to_value(&report).unwrap();
    for key in [
        "system",
        "params",
        "depth_per_step",
        "steps",
        "period",
        "latency_ms",
        "bytes_per_step",
        "max_abs_encrypted_minus_clear",
        "max_abs_quantized_minus_clear",
        "predicted_error_bound",
        "final_tracking_error",
    ] {
        assert!(value.get(key).is_some(), "missing {key}");
    }
    assert_eq!(value["params"]["log_n"], 14);
    assert_eq!(value["latency_ms"]["p99"], 20.0);
    assert_eq!(value["bytes_per_step"]["down"], 2000);
    assert_eq!(value["predicted_error_bound"], 1e-3);
    assert!(value.get("certificate").is_none());

    let dir = std::env::temp_dir().join(format!("flatcrypt-loop-{}-report", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("report.json");
    report.write_json(&path).unwrap();
    let back: Report = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(back, report);
}

#[test]
fn percentiles_interpolate_between_ranks() {
    let v: Vec<f64> = (1..=100).map(f64::from).collect();
    assert_eq!(percentile_sorted(&v, 0.5), Some(50.5));
    assert!((percentile_sorted(&v, 0.99).unwrap() - 99.01).abs() < 1e-12);
    assert_eq!(percentile_sorted(&v, 0.0), Some(1.0));
    assert_eq!(percentile_sorted(&v, 1.0), Some(100.0));
    assert_eq!(percentile_sorted(&[], 0.5), None);
    assert_eq!(percentile_sorted(&v, 1.5), None);
    assert_eq!(percentile_sorted(&v, f64::NAN), None);

    let samples: Vec<Duration> = (0..10).rev().map(Duration::from_millis).collect();
    let l = LatencyMs::from_durations(&samples).unwrap();
    let close = |got: f64, exact: f64| (got / exact - 1.0).abs() <= Histogram::RESOLUTION;
    assert!(close(l.p50, 4.5) && close(l.p99, 8.91), "{l:?}");
    assert!(LatencyMs::from_durations(&[]).is_none());
}

proptest::proptest! {
    /// The histogram's percentiles are the exact ones within its stated
    /// resolution (for durations inside its range, 100 ns to hours).
    #[test]
    fn histogram_percentiles_are_within_the_resolution(
        micros in proptest::collection::vec(1u64..10_000_000, 1..300),
        q in 0.0f64..=1.0,
    ) {
        let mut h = Histogram::new();
        let mut exact: Vec<f64> = micros.iter().map(|&u| u as f64 * 1e-3).collect();
        micros.iter().for_each(|&u| h.record(Duration::from_micros(u)));
        exact.sort_by(f64::total_cmp);
        let want = percentile_sorted(&exact, q).unwrap();
        let got = h.percentile_ms(q).unwrap();
        proptest::prop_assert_eq!(h.count(), micros.len() as u64);
        proptest::prop_assert!((got / want - 1.0).abs() <= Histogram::RESOLUTION, "{} vs {}", got, want);
    }

    /// Percentiles lie within the data and grow with q.
    #[test]
    fn percentiles_are_bounded_and_monotone(
        mut v in proptest::collection::vec(0.0f64..1e3, 1..200),
        q1 in 0.0f64..=1.0,
        q2 in 0.0f64..=1.0,
    ) {
        v.sort_by(f64::total_cmp);
        let (lo, hi) = (q1.min(q2), q1.max(q2));
        let a = percentile_sorted(&v, lo).unwrap();
        let b = percentile_sorted(&v, hi).unwrap();
        proptest::prop_assert!(v[0] <= a && a <= b && b <= v[v.len() - 1]);
    }
}

#[test]
fn the_deviation_check_names_the_first_sample_outside_the_radius() {
    let rec = two_modes();
    let worst = max_abs_state_diff(&rec, "encrypted", "clear").unwrap();
    let largest = worst.values().fold(0.0f64, |a, &b| a.max(b));
    // A radius above every deviation is never left...
    let inside = DeviationCheck::of(&rec, "encrypted", "clear", 1e3).unwrap();
    assert_eq!(inside.bound_violated, None);
    assert!(inside.measured >= largest);
    // ...one below the largest is, at a recorded sample time.
    let outside = DeviationCheck::of(&rec, "encrypted", "clear", largest / 2.0).unwrap();
    let t = outside.bound_violated.expect("violated");
    assert!(rec.mode_rows("encrypted").any(|r| r.t == t));
}
