//! Latency percentiles of the per-sample round trip (encode, cloud step,
//! decode), reported as `latency_ms` in `report.json`.
//!
//! The tail (p99) matters as much as the median: a control loop misses its
//! deadline on its slowest samples, not its typical ones. Durations are
//! counted in a [`Histogram`] of fixed size, so a plant that runs for
//! hours keeps its percentiles in the same memory as one that runs for
//! seconds.

use std::time::Duration;

/// Buckets per doubling: a bucket spans a factor 2^(1/128), so a
/// percentile is within [`Histogram::RESOLUTION`] of the exact one.
const PER_OCTAVE: usize = 128;
/// Doublings above [`FLOOR_NS`] covered (100 ns · 2^40 ≈ 30 hours).
const OCTAVES: usize = 40;
/// The smallest duration told apart from zero, in nanoseconds.
const FLOOR_NS: f64 = 100.0;

/// Durations counted in logarithmic buckets (100 ns to about 30 h, 5120
/// buckets): constant memory however long a run is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Histogram {
    counts: Vec<u64>,
    total: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: vec![0; PER_OCTAVE * OCTAVES + 1],
            total: 0,
        }
    }
}

impl Histogram {
    /// Largest relative error of a reported percentile: half a bucket,
    /// 2^(1/256) − 1 ≈ 0.27 %.
    pub const RESOLUTION: f64 = 0.002_711_275;

    /// An empty histogram.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one duration (below 100 ns in the first bucket, above ~30 h
    /// in the last).
    pub fn record(&mut self, d: Duration) {
        let ns = d.as_nanos() as f64;
        let i = if ns <= FLOOR_NS {
            0
        } else {
            ((ns / FLOOR_NS).log2() * PER_OCTAVE as f64).floor() as usize + 1
        };
        let last = self.counts.len() - 1;
        self.counts[i.min(last)] += 1;
        self.total += 1;
    }

    /// Adds `other`'s counts (sets of a fleet that ran side by side).
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.total += other.total;
    }

    /// Durations counted.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The geometric middle of bucket `i`, in milliseconds.
    fn value_ms(i: usize) -> f64 {
        if i == 0 {
            return FLOOR_NS / 2.0 * 1e-6;
        }
        FLOOR_NS * ((i as f64 - 0.5) / PER_OCTAVE as f64).exp2() * 1e-6
    }

    /// The value of the sample of rank `r` (0-based, ascending), in ms.
    fn at_rank(&self, r: u64) -> f64 {
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen > r {
                return Self::value_ms(i);
            }
        }
        Self::value_ms(self.counts.len() - 1)
    }

    /// The `q`-quantile in milliseconds, interpolated between closest ranks
    /// as [`percentile_sorted`] does; `None` when empty or `q` is outside
    /// `[0, 1]`.
    pub fn percentile_ms(&self, q: f64) -> Option<f64> {
        if self.total == 0 || !(0.0..=1.0).contains(&q) {
            return None;
        }
        let pos = q * (self.total - 1) as f64;
        let (lo, hi) = (pos.floor() as u64, pos.ceil() as u64);
        let (a, b) = (self.at_rank(lo), self.at_rank(hi));
        Some(a + (pos - lo as f64) * (b - a))
    }
}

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
    pub fn from_histogram(h: &Histogram) -> Option<Self> {
        Some(LatencyMs {
            p50: h.percentile_ms(0.50)?,
            p99: h.percentile_ms(0.99)?,
        })
    }

    /// Summarise a list of durations (through a [`Histogram`]).
    pub fn from_durations(samples: &[Duration]) -> Option<Self> {
        let mut h = Histogram::new();
        samples.iter().for_each(|&d| h.record(d));
        Self::from_histogram(&h)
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
