//! `report.json`: the numbers a run is judged by, and the helpers that compute
//! them from a [`Recording`].
//!
//! The report compares modes of one recording (encrypted vs clear, quantized
//! vs clear) sample by sample, so it shows the cost of encryption directly,
//! next to the error bound predicted before anything was encrypted.

use super::latency::LatencyMs;
use super::record::{Group, RecordError, Recording, group_values};
use std::collections::BTreeMap;
use std::path::Path;

/// The CKKS parameters a run used, as the planner chose them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParamsReport {
    /// log2 of the ring degree N.
    pub log_n: u32,
    /// Bit sizes of the ciphertext moduli chain q_0 … q_L.
    pub moduli_bits: Vec<u32>,
    /// Bit sizes of the special (key-switching) moduli.
    pub special_bits: Vec<u32>,
    /// log2 of the scale Δ.
    pub log_scale: u32,
    /// Estimated classical security in bits (from the HE standard table).
    pub security_bits: u32,
}

/// Wire traffic per sample, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BytesPerStep {
    /// Plant → cloud.
    pub up: u64,
    /// Cloud → plant.
    pub down: u64,
    /// The same bytes per kind of value.
    pub by_kind: BytesByKind,
}

/// A sample's payload bytes per kind of value: what a layout sends where.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BytesByKind {
    /// Plant → cloud: reference values encoded ahead of the sample (0 when
    /// the layout carries the reference inside the sample's value).
    pub reference: u64,
    /// Plant → cloud: the sample's own values (estimate, measurements,
    /// features — and the reference, in the regions layout).
    pub sample: u64,
    /// Cloud → plant: the reply.
    pub reply: u64,
}

impl From<crate::closed_loop::run::SampleBytes> for BytesPerStep {
    fn from(b: crate::closed_loop::run::SampleBytes) -> Self {
        BytesPerStep {
            up: b.up() as u64,
            down: b.down() as u64,
            by_kind: BytesByKind {
                reference: b.reference as u64,
                sample: b.sample as u64,
                reply: b.reply as u64,
            },
        }
    }
}

/// A predicted error bound: one number for all states, or one per state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum ErrorBound {
    /// One bound on every compared component.
    Uniform(f64),
    /// A bound per column name.
    PerColumn(BTreeMap<String, f64>),
}

/// Everything `report.json` holds. Maps are keyed by column or mode name;
/// non-finite numbers serialize as `null` (JSON has no NaN).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// The flat system's name (e.g. `"unicycle"`).
    pub system: String,
    /// CKKS parameters.
    pub params: ParamsReport,
    /// Multiplicative depth consumed per sample (from the `Bound` dry run).
    pub depth_per_step: u32,
    /// Samples simulated.
    pub steps: usize,
    /// Sampling period T in seconds.
    pub period: f64,
    /// Per-sample round-trip latency of the encrypted loop (absent without
    /// an encrypted run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency_ms: Option<LatencyMs>,
    /// Wire traffic per sample of the encrypted loop (absent without an
    /// encrypted run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bytes_per_step: Option<BytesPerStep>,
    /// Max over samples of |encrypted − clear|, per state.
    pub max_abs_encrypted_minus_clear: BTreeMap<String, f64>,
    /// Max over samples of |quantized − clear|, per state (empty if no
    /// quantized run).
    pub max_abs_quantized_minus_clear: BTreeMap<String, f64>,
    /// The error the `Bound` analysis predicted before encrypting.
    pub predicted_error_bound: Option<ErrorBound>,
    /// How the encrypted run decrypted (flooding, budget, count, re-keys).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decryption: Option<crate::scalar::DecryptionReport>,
    /// Tracking error at the last sample, per mode.
    pub final_tracking_error: BTreeMap<String, f64>,
    /// The measured encrypted − clear state deviation against the
    /// certificate's predicted radius (absent without an encrypted run or a
    /// state radius).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deviation_check: Option<DeviationCheck>,
    /// What the plant's command guard did in the encrypted run (absent
    /// without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commands: Option<CommandReport>,
    /// The link to a remote cloud (plant program only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<NetworkReport>,
    /// A fleet's numbers over every robot (absent for one robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fleet: Option<FleetReport>,
    /// Practical-stability certificate (Theorem 2), when computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate: Option<serde_json::Value>,
}

/// A fleet's numbers, over every robot (not only the recorded ones).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FleetReport {
    /// Robots R.
    pub robots: usize,
    /// Robots side by side in one set of ciphertexts.
    pub robots_per_ciphertext: usize,
    /// Sets of ciphertexts (run in parallel, each with its own keys).
    pub ciphertext_sets: usize,
    /// Robots with rows in `trajectory.csv`.
    pub recorded_robots: usize,
    /// Final tracking error ‖h(x) − h(x_ref)‖ over the robots, of the
    /// encrypted run (the clear one without it).
    pub tracking_error: Spread,
    /// The mode `tracking_error` is of.
    pub tracking_error_mode: String,
    /// Max over every robot, state and sample of |encrypted − clear|
    /// (absent without an encrypted run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_abs_encrypted_minus_clear: Option<f64>,
    /// A sample's bytes up and down, every set, divided by R.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bytes_per_robot_per_step: Option<f64>,
    /// The fleet sample's median latency divided by R, microseconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_per_robot_us: Option<f64>,
    /// Robots that stopped while the others went on (a singular input
    /// map, say), by index, in every mode.
    pub stopped: Vec<StoppedReport>,
}

/// Median, 99th percentile and maximum of a quantity over the robots.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spread {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest (NaN, written null, if any robot's is).
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (NaN counts as the largest).
    pub fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |q| super::latency::percentile_sorted(&v, q).unwrap_or(f64::NAN);
        let max = if v.iter().any(|x| x.is_nan()) {
            f64::NAN
        } else {
            v.last().copied().unwrap_or(f64::NAN)
        };
        Spread {
            p50: q(0.5),
            p99: q(0.99),
            max,
        }
    }
}

/// A robot of a fleet that stopped in one mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StoppedReport {
    /// The mode it stopped in.
    pub mode: String,
    /// Its index.
    pub robot: usize,
    /// When.
    pub t: f64,
    /// Why.
    pub reason: String,
}

/// Max over every robot and sample of |a − b| per state, from a fleet's
/// trace (robots compared over the samples both modes have; NaN
/// propagates).
pub fn fleet_state_diff(
    rec: &Recording,
    a: &str,
    b: &str,
) -> Result<BTreeMap<String, f64>, ReportError> {
    let n = rec.state_names().len();
    let mut max = vec![0.0f64; n];
    for_each_pair(rec, a, b, |x, y| {
        for (i, (xa, xb)) in x.iter().zip(y).enumerate() {
            let d = (xa - xb).abs();
            if d.is_nan() || d > max[i % n] {
                max[i % n] = d;
            }
        }
    })?;
    Ok(rec.state_names().iter().cloned().zip(max).collect())
}

/// [`DeviationCheck`] over every robot of a fleet's trace: the largest
/// ‖x_a − x_b‖₂ of any robot at any sample, and the first sample time any
/// robot left the radius.
pub fn fleet_deviation(
    rec: &Recording,
    a: &str,
    b: &str,
    period: f64,
    predicted: f64,
) -> Result<DeviationCheck, ReportError> {
    let n = rec.state_names().len().max(1);
    let mut check = DeviationCheck {
        predicted,
        measured: 0.0,
        bound_violated: None,
    };
    for_each_pair(rec, a, b, |x, y| {
        for (k, (xs, ys)) in x.chunks(n).zip(y.chunks(n)).enumerate() {
            let d = xs
                .iter()
                .zip(ys)
                .map(|(p, q)| (p - q).powi(2))
                .sum::<f64>()
                .sqrt();
            if d.is_nan() || d > predicted {
                let t = k as f64 * period;
                check.bound_violated = Some(check.bound_violated.map_or(t, |v: f64| v.min(t)));
            }
            check.measured = check
                .measured
                .max(if d.is_nan() { f64::INFINITY } else { d });
        }
    })?;
    Ok(check)
}

/// `f` on the states of every robot both modes traced, over their common
/// samples.
fn for_each_pair(
    rec: &Recording,
    a: &str,
    b: &str,
    mut f: impl FnMut(&[f64], &[f64]),
) -> Result<(), ReportError> {
    let trace = rec.trace().ok_or_else(|| RecordError::Missing {
        name: "fleet trace".into(),
    })?;
    for ((mode, robot), ta) in trace
        .robots
        .range((a.to_string(), 0)..=(a.to_string(), usize::MAX))
    {
        debug_assert_eq!(mode, a);
        if let Some(tb) = trace.robots.get(&(b.to_string(), *robot)) {
            let common = ta.states.len().min(tb.states.len());
            f(&ta.states[..common], &tb.states[..common]);
        }
    }
    Ok(())
}

/// Decrypted commands the plant did not apply as they came.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CommandReport {
    /// Saturated to the system's input limits.
    pub commands_clipped: u64,
    /// Not finite: the held last input was applied instead.
    pub commands_rejected: u64,
}

/// What the plant measured of its link to a remote cloud.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetworkReport {
    /// Round trip of an answered sample (request sent to reply read);
    /// absent when none was answered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtt_ms: Option<LatencyMs>,
    /// Bytes of every session setup (public plan, evaluation keys, gains).
    pub setup_bytes: u64,
    /// Time from connecting to the cloud's first `Ready`.
    pub setup_ms: f64,
    /// Samples without a usable reply by their deadline (`--pace realtime`).
    pub deadline_misses: u64,
    /// Samples run on the fallback input (no reply in time, or no session).
    pub fallback_samples: u64,
    /// Sessions opened again, under fresh keys, after the cloud lost one.
    pub reconnects: u64,
    /// Observer restarts from the measurements (one per reconnect).
    pub observer_restarts: u64,
}

/// max over samples of ‖x_encrypted − x_clear‖₂ against the radius the
/// certificate predicts for it (`radius_state`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DeviationCheck {
    /// The certified radius of ‖x_encrypted − x_clear‖₂.
    pub predicted: f64,
    /// The largest measured deviation.
    pub measured: f64,
    /// The first sample time at which the measured deviation exceeded the
    /// predicted radius; `null` when it never did.
    pub bound_violated: Option<f64>,
}

impl DeviationCheck {
    /// Compares `mode` with `baseline` in `rec`, sample by sample.
    pub fn of(
        rec: &Recording,
        mode: &str,
        baseline: &str,
        predicted: f64,
    ) -> Result<DeviationCheck, ReportError> {
        let mut check = DeviationCheck {
            predicted,
            measured: 0.0,
            bound_violated: None,
        };
        for (index, (a, b)) in rec.mode_rows(mode).zip(rec.mode_rows(baseline)).enumerate() {
            if a.t != b.t {
                return Err(ReportError::TimeMismatch {
                    a: mode.into(),
                    b: baseline.into(),
                    index,
                    ta: a.t,
                    tb: b.t,
                });
            }
            let d = a
                .state
                .iter()
                .zip(&b.state)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt();
            // NaN counts as a violation.
            if (d.is_nan() || d > predicted) && check.bound_violated.is_none() {
                check.bound_violated = Some(a.t);
            }
            check.measured = check
                .measured
                .max(if d.is_nan() { f64::INFINITY } else { d });
        }
        Ok(check)
    }
}

/// Why a report could not be computed or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A mode or column is missing from the recording.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Two modes disagree on a sample time, so they cannot be compared.
    #[error("modes {a:?} and {b:?} differ in time at sample {index}: {ta} vs {tb}")]
    TimeMismatch {
        /// First mode.
        a: String,
        /// Second mode.
        b: String,
        /// Sample index within each mode.
        index: usize,
        /// Its time in `a`.
        ta: f64,
        /// Its time in `b`.
        tb: f64,
    },
    /// Serializing failed.
    #[error("serializing report: {0}")]
    Json(#[from] serde_json::Error),
    /// Writing failed.
    #[error("writing {path}: {source}")]
    Io {
        /// File being written.
        path: std::path::PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
}

impl Report {
    /// Write as pretty-printed JSON (typically `report.json`).
    pub fn write_json(&self, path: &Path) -> Result<(), ReportError> {
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(path, text + "\n").map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Max over samples of |a − b| for each state column, comparing mode `a`
/// and mode `b` sample by sample.
///
/// If one run stopped early, only the common prefix is compared. A NaN
/// difference makes that column NaN (a diverged run must not look good).
pub fn max_abs_state_diff(
    rec: &Recording,
    a: &str,
    b: &str,
) -> Result<BTreeMap<String, f64>, ReportError> {
    for mode in [a, b] {
        if rec.mode_rows(mode).next().is_none() {
            return Err(RecordError::Missing { name: mode.into() }.into());
        }
    }
    let mut max = vec![0.0f64; rec.state_names().len()];
    for (index, (ra, rb)) in rec.mode_rows(a).zip(rec.mode_rows(b)).enumerate() {
        let tol = 1e-9 * ra.t.abs().max(1.0);
        if (ra.t - rb.t).abs() > tol {
            return Err(ReportError::TimeMismatch {
                a: a.into(),
                b: b.into(),
                index,
                ta: ra.t,
                tb: rb.t,
            });
        }
        for (m, (xa, xb)) in max.iter_mut().zip(ra.state.iter().zip(&rb.state)) {
            let d = (xa - xb).abs();
            // Propagate NaN, unlike f64::max.
            if d.is_nan() || d > *m {
                *m = d;
            }
        }
    }
    Ok(rec.state_names().iter().cloned().zip(max).collect())
}

/// Euclidean tracking error at the last sample of `mode`, over the given
/// `(state column, reference column)` pairs, e.g. `[("x", "x_ref"), ("y", "y_ref")]`.
///
/// Angles are compared as recorded (no wrapping); pick the position
/// columns for the usual metric.
pub fn final_tracking_error(
    rec: &Recording,
    mode: &str,
    pairs: &[(&str, &str)],
) -> Result<f64, ReportError> {
    let last = rec
        .mode_rows(mode)
        .last()
        .ok_or_else(|| RecordError::Missing { name: mode.into() })?;
    let mut sum = 0.0;
    for (state, reference) in pairs {
        let value = |name: &str| -> Result<f64, RecordError> {
            let (group, i) = rec.locate(name)?;
            Ok(group_values(last, group)[i])
        };
        let e = value(state)? - value(reference)?;
        sum += e * e;
    }
    Ok(sum.sqrt())
}

/// The default tracking pairs: every state `s` that has a reference column
/// named `s_ref`.
pub fn tracking_pairs(rec: &Recording) -> Vec<(&str, &str)> {
    rec.state_names()
        .iter()
        .filter_map(|s| {
            let (group, i) = rec.locate(&format!("{s}_ref")).ok()?;
            (group == Group::Reference).then(|| (s.as_str(), rec.reference_names()[i].as_str()))
        })
        .collect()
}
