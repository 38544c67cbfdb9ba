//! Latency percentiles of the per-sample round trip (encode, cloud step,
//! decode), reported as `latency_ms` in `report.json`.
//!
//! The tail (p99) matters as much as the median: a control loop misses its
//! deadline on its slowest samples, not its typical ones.

use std::time::Duration;

/// Median and 99th percentile in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LatencyMs {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
}

impl LatencyMs {
    /// Summarise a run's samples; `None` when there are none.
    pub fn from_durations(samples: &[Duration]) -> Option<Self> {
        let mut ms: Vec<f64> = samples.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        Some(LatencyMs {
            p50: percentile_sorted(&ms, 0.50)?,
            p99: percentile_sorted(&ms, 0.99)?,
        })
    }
}

/// The `q`-quantile (`0 ≤ q ≤ 1`) of ascending `sorted` values, linearly
/// interpolated between closest ranks (numpy's default). `None` when empty
/// or `q` is outside `[0, 1]`.
pub fn percentile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&q) {
        return None;
    }
    let pos = q * (sorted.len() - 1) as f64;
    // pos ∈ [0, len-1], so both indices are in range.
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let frac = pos - lo as f64;
    Some(sorted[lo] + frac * (sorted[hi] - sorted[lo]))
}
