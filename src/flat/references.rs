//! Reference trajectories of the flat outputs: any function of time
//! evaluated on jets ([`Trajectory`]), so that z_ref and v_ref = z^(γ) come
//! with exact derivatives. Circle, figure eight, rest to rest and sampled
//! waypoints (from CSV, smoothed by a B-spline) are implementations;
//! [`Reference`] is the cheap-to-clone handle the closed loop holds.

use super::FlatError;
use crate::control::Chains;
use crate::flat::jet::{Jet, Real};
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A flat-output trajectory: a function of time, evaluated on a jet in t
/// (a jet of order k gives the derivatives up to k; order 0 the value).
pub trait Trajectory: Debug + Send + Sync {
    /// Number of flat outputs it describes.
    fn dim(&self) -> usize;

    /// The flat outputs at the time `t` (a jet in t), as jets.
    fn at(&self, t: &Jet) -> Vec<Jet>;

    /// Refuses parameters that would give NaN (checked before sampling).
    fn validate(&self) -> Result<(), FlatError> {
        Ok(())
    }

    /// The highest derivative that is continuous (`None`: all of them). A
    /// system whose chains are longer needs a smoother reference.
    fn smoothness(&self) -> Option<usize> {
        None
    }
}

/// The reference a loop follows: a shared [`Trajectory`], cloned for free.
#[derive(Debug, Clone)]
pub struct Reference(Arc<dyn Trajectory>);

/// The Brunovsky reference at one time: what the plant encrypts for the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSample {
    /// z_ref stacked like the Brunovsky state.
    pub z_ref: Vec<f64>,
    /// v_ref,i = z_ref,i^(γᵢ).
    pub v_ref: Vec<f64>,
}

fn bad(reason: impl Into<String>) -> Result<(), FlatError> {
    Err(FlatError::BadReference {
        reason: reason.into(),
    })
}

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// (cx + r sin ωt, cy − r cos ωt). The paper's unit circle is center (0, 0),
/// radius 1, rate 1: z₁ = (sin t, cos t), z₂ = (−cos t, sin t).
#[derive(Debug, Clone, PartialEq)]
pub struct Circle {
    /// Center (cx, cy).
    pub center: [f64; 2],
    /// Radius r.
    pub radius: f64,
    /// Angular rate ω (rad/s).
    pub rate: f64,
}

impl Trajectory for Circle {
    fn dim(&self) -> usize {
        2
    }
    fn at(&self, t: &Jet) -> Vec<Jet> {
        let phase = t.clone() * self.rate;
        let (s, c) = phase.sin_cos();
        vec![
            s * self.radius + self.center[0],
            -(c * self.radius) + self.center[1],
        ]
    }
    fn validate(&self) -> Result<(), FlatError> {
        if finite(&[self.center[0], self.center[1], self.radius, self.rate]) {
            Ok(())
        } else {
            bad("circle: non-finite parameter")
        }
    }
}

/// Lemniscate of Gerono (cx + a sin ωt, cy + (a/2) sin 2ωt); its speed never vanishes.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureEight {
    /// Center (cx, cy).
    pub center: [f64; 2],
    /// Half-width a.
    pub size: f64,
    /// Rate ω (rad/s).
    pub rate: f64,
}

impl Trajectory for FigureEight {
    fn dim(&self) -> usize {
        2
    }
    fn at(&self, t: &Jet) -> Vec<Jet> {
        let phase = t.clone() * self.rate;
        vec![
            phase.clone().sin() * self.size + self.center[0],
            (phase * 2.0).sin() * (self.size / 2.0) + self.center[1],
        ]
    }
    fn validate(&self) -> Result<(), FlatError> {
        if finite(&[self.center[0], self.center[1], self.size, self.rate]) {
            Ok(())
        } else {
            bad("figure eight: non-finite parameter")
        }
    }
}

/// From `from` (at rest) to `to` (at rest) over [start, start + duration],
/// along the smoothstep of degree 2s + 1 (derivatives 1..=s vanish at both ends).
#[derive(Debug, Clone, PartialEq)]
pub struct RestToRest {
    /// Start point (one entry per flat output).
    pub from: Vec<f64>,
    /// End point.
    pub to: Vec<f64>,
    /// Start time.
    pub start: f64,
    /// Duration (> 0).
    pub duration: f64,
    /// s: at least the largest γᵢ, so that v_ref is continuous.
    pub smoothness: usize,
}

/// Coefficients a₀..a_{2s+1} of the smoothstep S(τ) = τ^{s+1} Σₖ C(s+k,k) C(2s+1,s−k) (−τ)ᵏ.
fn smoothstep_coeffs(s: usize) -> Vec<f64> {
    let binom =
        |n: usize, k: usize| (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64);
    let mut a = vec![0.0; 2 * s + 2];
    for k in 0..=s {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        a[s + 1 + k] = sign * binom(s + k, k) * binom(2 * s + 1, s - k);
    }
    a
}

impl Trajectory for RestToRest {
    fn dim(&self) -> usize {
        self.from.len()
    }
    fn at(&self, t: &Jet) -> Vec<Jet> {
        let tau = (t.clone() - self.start) / self.duration;
        let zero = t.clone() * 0.0;
        let s = if tau.value() <= 0.0 {
            zero
        } else if tau.value() >= 1.0 {
            zero + 1.0
        } else {
            let a = smoothstep_coeffs(self.smoothness);
            a.iter().rev().fold(zero, |acc, c| acc * tau.clone() + *c)
        };
        self.from
            .iter()
            .zip(&self.to)
            .map(|(p, q)| s.clone() * (q - p) + *p)
            .collect()
    }
    fn validate(&self) -> Result<(), FlatError> {
        if self.from.len() != self.to.len() || self.from.is_empty() {
            return bad("rest to rest: from and to need the same non-zero length");
        }
        if !(finite(&self.from)
            && finite(&self.to)
            && self.start.is_finite()
            && self.duration > 0.0
            && self.duration.is_finite())
        {
            return bad(
                "rest to rest: needs finite points and start, and a positive finite duration",
            );
        }
        Ok(())
    }
    fn smoothness(&self) -> Option<usize> {
        Some(self.smoothness)
    }
}

impl Reference {
    /// Any trajectory as a reference (validated when sampled).
    pub fn new(trajectory: impl Trajectory + 'static) -> Self {
        Reference(Arc::new(trajectory))
    }

    /// The paper's reference: the unit circle at 1 rad/s.
    pub fn paper_circle() -> Self {
        Reference::circle([0.0, 0.0], 1.0, 1.0)
    }

    /// A [`Circle`].
    pub fn circle(center: [f64; 2], radius: f64, rate: f64) -> Self {
        Reference::new(Circle {
            center,
            radius,
            rate,
        })
    }

    /// A [`FigureEight`].
    pub fn figure_eight(center: [f64; 2], size: f64, rate: f64) -> Self {
        Reference::new(FigureEight { center, size, rate })
    }

    /// A [`RestToRest`] move.
    pub fn rest_to_rest(
        from: Vec<f64>,
        to: Vec<f64>,
        start: f64,
        duration: f64,
        smoothness: usize,
    ) -> Self {
        Reference::new(RestToRest {
            from,
            to,
            start,
            duration,
            smoothness,
        })
    }

    /// Sampled waypoints from a CSV file, smoothed so that derivatives up
    /// to `order` are continuous (see [`Waypoints`]).
    pub fn from_csv_file(path: impl AsRef<Path>, order: usize) -> Result<Self, WaypointError> {
        Ok(Reference::new(Waypoints::from_csv_file(path, order)?))
    }

    /// The trajectory behind the handle, to sample or inspect it without
    /// the handle's validation.
    pub fn trajectory(&self) -> &dyn Trajectory {
        self.0.as_ref()
    }

    /// Number of flat outputs it describes.
    pub fn dim(&self) -> usize {
        self.0.dim()
    }

    /// Refuses parameters that would give NaN.
    pub fn validate(&self) -> Result<(), FlatError> {
        self.0.validate()
    }

    /// The flat outputs at the time `t` (a jet in t gives their derivatives).
    pub fn at(&self, t: &Jet) -> Vec<Jet> {
        self.0.at(t)
    }

    /// z_ref and v_ref at time `t` for the given chains (exact derivatives).
    pub fn sample(&self, t: f64, chains: &Chains) -> Result<ReferenceSample, FlatError> {
        self.validate()?;
        if chains.count() != self.dim() {
            return Err(FlatError::BadReference {
                reason: format!(
                    "describes {} flat outputs, the system has {}",
                    self.dim(),
                    chains.count()
                ),
            });
        }
        let order = chains.orders().iter().copied().max().unwrap_or(0);
        if let Some(s) = self.0.smoothness()
            && s < order
        {
            return Err(FlatError::BadReference {
                reason: format!(
                    "continuous up to derivative {s}, the chains need derivative {order} (v_ref)"
                ),
            });
        }
        let jets = self.at(&Jet::variable(t, order));
        let mut out = ReferenceSample {
            z_ref: Vec::with_capacity(chains.dim()),
            v_ref: Vec::new(),
        };
        for (jet, &g) in jets.iter().zip(chains.orders()) {
            // The expansion holds every derivative up to `order` ≥ g.
            out.z_ref
                .extend((0..g).map(|k| jet.derivative(k).unwrap_or(f64::NAN)));
            out.v_ref.push(jet.derivative(g).unwrap_or(f64::NAN));
        }
        if !(finite(&out.z_ref) && finite(&out.v_ref)) {
            return Err(FlatError::BadReference {
                reason: format!("not finite at t = {t}"),
            });
        }
        Ok(out)
    }
}

/// Why a waypoint file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum WaypointError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file, named in the message because the OS error is not.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A field is not a number.
    #[error("line {line}, column {column}: {text:?} is not a number")]
    NotANumber {
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// The field's text as read, to show what was wrong.
        text: String,
    },
    /// A number is NaN or infinite.
    #[error("line {line}, column {column}: not finite")]
    NotFinite {
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
    },
    /// A row with a different number of fields than the first.
    #[error("line {line}: {got} fields, expected {expected} (t and one column per flat output)")]
    RowLength {
        /// Line (1-based).
        line: usize,
        /// Fields of the first row.
        expected: usize,
        /// Fields of this row.
        got: usize,
    },
    /// Fewer than two columns.
    #[error("line {line}: needs a time column and at least one flat output")]
    NoOutputs {
        /// Line (1-based).
        line: usize,
    },
    /// Times must increase strictly.
    #[error("line {line}: time {time} does not come after {previous}")]
    NotIncreasing {
        /// Line (1-based).
        line: usize,
        /// This row's time.
        time: f64,
        /// The previous row's time.
        previous: f64,
    },
    /// A different number of times and points.
    #[error("{times} times for {points} points")]
    Mismatch {
        /// Times given.
        times: usize,
        /// Points given.
        points: usize,
    },
    /// Too few waypoints for a spline of the needed smoothness.
    #[error("{got} waypoints, a spline continuous to derivative {order} needs at least {needed}")]
    TooFew {
        /// Waypoints read.
        got: usize,
        /// Derivative order asked for.
        order: usize,
        /// Waypoints needed (order + 2).
        needed: usize,
    },
}

/// Waypoints (tᵢ, zᵢ) smoothed by the B-spline of degree p = order + 1 whose
/// control points are the waypoints (Schoenberg's variation-diminishing
/// spline, knots by averaging the times): derivatives up to `order` are
/// continuous, noise is smoothed rather than interpolated, straight
/// stretches at a steady pace stay straight (beyond the first and last p
/// waypoints, where the clamped ends bend them), and the curve starts and
/// ends at the first and last waypoint. Before the first time and after the last it holds the end
/// point, so start and end at rest (repeat a waypoint p times) for a
/// reference that is smooth there too. Evaluated on jets by de Boor's
/// algorithm, so its derivatives are exact.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoints {
    times: Vec<f64>,
    points: Vec<Vec<f64>>,
    knots: Vec<f64>,
    degree: usize,
}

impl Waypoints {
    /// The spline through `points[i]` at `times[i]` (strictly increasing),
    /// continuous to derivative `order`. Line numbers in errors count rows.
    pub fn new(
        times: Vec<f64>,
        points: Vec<Vec<f64>>,
        order: usize,
    ) -> Result<Self, WaypointError> {
        let degree = order + 1;
        let needed = degree + 1;
        if times.len() < needed {
            return Err(WaypointError::TooFew {
                got: times.len(),
                order,
                needed,
            });
        }
        if points.len() != times.len() {
            return Err(WaypointError::Mismatch {
                times: times.len(),
                points: points.len(),
            });
        }
        let width = points.first().map_or(0, Vec::len);
        for (i, (t, p)) in times.iter().zip(&points).enumerate() {
            if width == 0 {
                return Err(WaypointError::NoOutputs { line: i + 1 });
            }
            if p.len() != width {
                return Err(WaypointError::RowLength {
                    line: i + 1,
                    expected: width + 1,
                    got: p.len() + 1,
                });
            }
            if let Some(c) = std::iter::once(t).chain(p).position(|x| !x.is_finite()) {
                return Err(WaypointError::NotFinite {
                    line: i + 1,
                    column: c + 1,
                });
            }
        }
        for (i, w) in times.windows(2).enumerate() {
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(WaypointError::NotIncreasing {
                    line: i + 2,
                    time: w[1],
                    previous: w[0],
                });
            }
        }
        let n = times.len() - 1;
        let mut knots = vec![times[0]; degree + 1];
        for j in 1..=n - degree {
            knots.push(times[j..j + degree].iter().sum::<f64>() / degree as f64);
        }
        knots.extend(std::iter::repeat_n(times[n], degree + 1));
        Ok(Waypoints {
            times,
            points,
            knots,
            degree,
        })
    }

    /// Reads `t, z1, z2, …` rows (comma separated; an optional header line
    /// of names; blank lines and lines starting with `#` skipped).
    pub fn from_csv(text: &str, order: usize) -> Result<Self, WaypointError> {
        let mut times = Vec::new();
        let mut points = Vec::new();
        let mut width = None;
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            // A first line that is not numbers is a header of names.
            if width.is_none() && fields[0].parse::<f64>().is_err() {
                width = Some(fields.len());
                if fields.len() < 2 {
                    return Err(WaypointError::NoOutputs { line: line_no });
                }
                continue;
            }
            let expected = *width.get_or_insert(fields.len());
            if expected < 2 {
                return Err(WaypointError::NoOutputs { line: line_no });
            }
            if fields.len() != expected {
                return Err(WaypointError::RowLength {
                    line: line_no,
                    expected,
                    got: fields.len(),
                });
            }
            let mut row = Vec::with_capacity(expected);
            for (c, f) in fields.iter().enumerate() {
                let x: f64 = f.parse().map_err(|_| WaypointError::NotANumber {
                    line: line_no,
                    column: c + 1,
                    text: f.to_string(),
                })?;
                if !x.is_finite() {
                    return Err(WaypointError::NotFinite {
                        line: line_no,
                        column: c + 1,
                    });
                }
                row.push(x);
            }
            if let Some(&previous) = times.last()
                && row[0] <= previous
            {
                return Err(WaypointError::NotIncreasing {
                    line: line_no,
                    time: row[0],
                    previous,
                });
            }
            times.push(row[0]);
            points.push(row[1..].to_vec());
        }
        Waypoints::new(times, points, order)
    }

    /// [`Waypoints::from_csv`] of a file.
    pub fn from_csv_file(path: impl AsRef<Path>, order: usize) -> Result<Self, WaypointError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| WaypointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Waypoints::from_csv(&text, order)
    }

    /// The waypoint times, so callers can check the horizon is covered.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
}

impl Trajectory for Waypoints {
    fn dim(&self) -> usize {
        self.points[0].len()
    }

    fn at(&self, t: &Jet) -> Vec<Jet> {
        let (p, n) = (self.degree, self.times.len() - 1);
        let order = t.order();
        let (first, last) = (self.times[0], self.times[n]);
        let tv = t.value();
        if !(tv > first && tv < last) {
            // Held at the end point, at rest.
            let end = if tv <= first {
                &self.points[0]
            } else {
                &self.points[n]
            };
            return end.iter().map(|&z| Jet::constant(z, order)).collect();
        }
        // The knot span u_k ≤ t < u_{k+1}, k in p..=n.
        let k = (p..=n).rev().find(|&k| self.knots[k] <= tv).unwrap_or(p);
        (0..self.dim())
            .map(|dim| {
                let mut d: Vec<Jet> = (0..=p)
                    .map(|j| Jet::constant(self.points[j + k - p][dim], order))
                    .collect();
                for r in 1..=p {
                    for j in (r..=p).rev() {
                        let i = j + k - p;
                        let span = self.knots[i + p - r + 1] - self.knots[i];
                        let alpha = (t.clone() - self.knots[i]) * (1.0 / span);
                        d[j] = d[j - 1].clone() + (d[j].clone() - d[j - 1].clone()) * alpha;
                    }
                }
                d[p].clone()
            })
            .collect()
    }

    fn smoothness(&self) -> Option<usize> {
        Some(self.degree - 1)
    }
}
