//! Adaptive Dormand–Prince 5(4) integration of the continuous plant between
//! samples.
//!
//! The plant is simulated in continuous time with the inputs held constant
//! over each sampling period (zero-order hold), so the solver is called once
//! per sample on `[t_k, t_k + T]`. It advances with the 5th-order solution,
//! estimates the local error with the embedded 4th-order one, and reuses the
//! last stage of an accepted step as the first of the next (FSAL).
//! Divergence (NaN/inf), a step size collapsing to rounding level, or too
//! many steps are reported as [`OdeError`], never as a panic.

/// Error control and step-size controller settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance on each component.
    pub rtol: f64,
    /// Absolute tolerance on each component (dominates near zero).
    pub atol: f64,
    /// Safety factor applied to the optimal step-size estimate (< 1).
    pub safety: f64,
    /// Smallest factor by which one step may shrink the step size.
    pub min_factor: f64,
    /// Largest factor by which one step may grow the step size.
    pub max_factor: f64,
    /// Accepted plus rejected steps allowed in one call before giving up.
    pub max_steps: usize,
    /// First trial step; `None` picks one from the derivative's magnitude.
    pub initial_step: Option<f64>,
}

impl Default for Tolerances {
    /// Tight defaults suited to comparing against closed forms and to
    /// keeping plant integration error far below CKKS noise.
    fn default() -> Self {
        Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
            safety: 0.9,
            min_factor: 0.2,
            max_factor: 10.0,
            max_steps: 100_000,
            initial_step: None,
        }
    }
}

/// What an integration cost; useful for spotting stiffness and tuning.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Steps whose error estimate was within tolerance.
    pub accepted: usize,
    /// Steps retried with a smaller step size.
    pub rejected: usize,
    /// Evaluations of the right-hand side.
    pub evaluations: usize,
    /// Step size the controller proposes after the last accepted step
    /// (`None` if no step was taken); pass it as `initial_step` to the next
    /// call to skip the warm-up.
    pub next_step: Option<f64>,
}

/// Why an integration stopped before reaching `t1`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// A tolerance or controller setting is non-positive, non-finite or
    /// inconsistent (e.g. `min_factor > 1`).
    #[error("invalid tolerance setting {name} = {value}")]
    InvalidTolerance {
        /// The offending field of [`Tolerances`].
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The interval is not finite or runs backwards.
    #[error("invalid interval [{t0}, {t1}]")]
    InvalidInterval {
        /// Requested start.
        t0: f64,
        /// Requested end.
        t1: f64,
    },
    /// The state or its derivative became NaN or infinite (e.g. a division by
    /// zero at a flatness singularity).
    #[error("non-finite state or derivative at t = {t} (component {index})")]
    NonFinite {
        /// Time of the last accepted point.
        t: f64,
        /// First non-finite component.
        index: usize,
    },
    /// The step budget was exhausted (typically a stiff or blowing-up system).
    #[error("{max_steps} steps exhausted at t = {t} before reaching t1 = {t1}")]
    TooManySteps {
        /// The budget from [`Tolerances::max_steps`].
        max_steps: usize,
        /// How far the integration got.
        t: f64,
        /// Where it should have ended.
        t1: f64,
    },
    /// The step size shrank to rounding level: the solution is (nearly)
    /// singular at `t`.
    #[error("step size {h:e} underflows at t = {t}")]
    StepTooSmall {
        /// Time of the last accepted point.
        t: f64,
        /// The rejected step size.
        h: f64,
    },
}

// Dormand–Prince 5(4) tableau (Dormand & Prince 1980; Hairer–Nørsett–Wanner, Table 5.2).
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    // The 5th-order weights: stage 7 is evaluated at the new point (FSAL).
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order minus 4th-order weights: the local error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Integrate `ẋ = f(t, x)` from `t0` to `t1` in place with adaptive
/// Dormand–Prince 5(4). `f(t, x, dx)` writes the derivative into `dx`.
///
/// On error `x` holds the state at the last accepted time (named in the
/// error), so a caller can still record how far the plant got.
pub fn integrate(
    mut f: impl FnMut(f64, &[f64], &mut [f64]),
    t0: f64,
    t1: f64,
    x: &mut [f64],
    tol: &Tolerances,
) -> Result<Stats, OdeError> {
    check_tolerances(tol)?;
    if !t0.is_finite() || !t1.is_finite() || t1 < t0 {
        return Err(OdeError::InvalidInterval { t0, t1 });
    }
    let n = x.len();
    let mut stats = Stats::default();
    check_finite(x, t0)?;
    if t1 == t0 || n == 0 {
        stats.next_step = tol.initial_step;
        return Ok(stats);
    }
    let mut k = vec![vec![0.0; n]; 7];
    let mut stage = vec![0.0; n];
    let mut x_new = vec![0.0; n];
    f(t0, x, &mut k[0]);
    stats.evaluations += 1;
    check_finite(&k[0], t0)?;

    let span = t1 - t0;
    let mut h = match tol.initial_step {
        Some(h0) => h0.min(span),
        None => initial_step(x, &k[0], tol, span),
    };
    let mut t = t0;
    let mut rejected_last = false;
    // Set while trial steps produce NaN/inf, to name the cause if the step
    // size then collapses.
    let mut non_finite: Option<usize> = None;
    while t < t1 {
        if stats.accepted + stats.rejected >= tol.max_steps {
            return Err(OdeError::TooManySteps {
                max_steps: tol.max_steps,
                t,
                t1,
            });
        }
        let min_h = 16.0 * f64::EPSILON * t.abs().max(span);
        if h < min_h {
            return Err(match non_finite {
                Some(index) => OdeError::NonFinite { t, index },
                None => OdeError::StepTooSmall { t, h },
            });
        }
        // Land exactly on t1 rather than leaving a sliver step.
        let proposed = h;
        let last = t + 1.01 * h >= t1;
        if last {
            h = t1 - t;
        }
        for s in 1..7 {
            for i in 0..n {
                let incr: f64 = (0..s).map(|j| A[s][j] * k[j][i]).sum();
                stage[i] = x[i] + h * incr;
            }
            f(t + C[s] * h, &stage, &mut k[s]);
            stats.evaluations += 1;
        }
        // Stage 6 was evaluated at the 5th-order solution itself.
        x_new.copy_from_slice(&stage);
        let err = error_norm(&k, x, &x_new, h, tol);
        if !err.is_finite() {
            // A non-finite trial may just be a too-long step into a
            // singularity; shrink, and give up only at rounding level.
            non_finite = k
                .iter()
                .chain([&x_new])
                .find_map(|v| v.iter().position(|a| !a.is_finite()));
            stats.rejected += 1;
            rejected_last = true;
            h *= tol.min_factor;
            continue;
        }
        if err <= 1.0 {
            stats.accepted += 1;
            t = if last { t1 } else { t + h };
            x.copy_from_slice(&x_new);
            k.swap(0, 6); // FSAL: last stage is the next first stage.
            let grow = if err == 0.0 {
                tol.max_factor
            } else {
                (tol.safety * err.powf(-0.2)).clamp(tol.min_factor, tol.max_factor)
            };
            // After a rejection, do not grow immediately (Hairer's advice).
            let grow = if rejected_last { grow.min(1.0) } else { grow };
            rejected_last = false;
            non_finite = None;
            h *= grow;
            // A step truncated to land on t1 says little about the next one.
            stats.next_step = Some(if last { h.max(proposed) } else { h });
        } else {
            stats.rejected += 1;
            rejected_last = true;
            h *= (tol.safety * err.powf(-0.2)).clamp(tol.min_factor, 1.0);
        }
    }
    check_finite(x, t1)?;
    Ok(stats)
}

/// Scaled RMS norm of the embedded error estimate.
fn error_norm(k: &[Vec<f64>], x: &[f64], x_new: &[f64], h: f64, tol: &Tolerances) -> f64 {
    let n = x.len();
    let sum: f64 = (0..n)
        .map(|i| {
            let e: f64 = h * (0..7).map(|j| E[j] * k[j][i]).sum::<f64>();
            let scale = tol.atol + tol.rtol * x[i].abs().max(x_new[i].abs());
            (e / scale).powi(2)
        })
        .sum();
    (sum / n as f64).sqrt()
}

/// A first trial step from the size of the state and its derivative
/// (a simplified Hairer–Wanner heuristic); the controller corrects it.
fn initial_step(x: &[f64], dx: &[f64], tol: &Tolerances, span: f64) -> f64 {
    let n = x.len() as f64;
    let rms = |v: &mut dyn Iterator<Item = f64>| (v.map(|a| a * a).sum::<f64>() / n).sqrt();
    let scale = |i: usize| tol.atol + tol.rtol * x[i].abs();
    let d0 = rms(&mut (0..x.len()).map(|i| x[i] / scale(i)));
    let d1 = rms(&mut (0..x.len()).map(|i| dx[i] / scale(i)));
    let h = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h.min(span)
}

fn check_finite(v: &[f64], t: f64) -> Result<(), OdeError> {
    match v.iter().position(|a| !a.is_finite()) {
        Some(index) => Err(OdeError::NonFinite { t, index }),
        None => Ok(()),
    }
}

fn check_tolerances(tol: &Tolerances) -> Result<(), OdeError> {
    let checks = [
        ("rtol", tol.rtol, tol.rtol >= 0.0),
        (
            "atol",
            tol.atol,
            tol.atol >= 0.0 && tol.atol + tol.rtol > 0.0,
        ),
        ("safety", tol.safety, tol.safety > 0.0 && tol.safety <= 1.0),
        (
            "min_factor",
            tol.min_factor,
            tol.min_factor > 0.0 && tol.min_factor < 1.0,
        ),
        ("max_factor", tol.max_factor, tol.max_factor > 1.0),
        (
            "initial_step",
            tol.initial_step.unwrap_or(1.0),
            tol.initial_step.is_none_or(|h| h > 0.0),
        ),
    ];
    for (name, value, ok) in checks {
        if !ok || !value.is_finite() {
            return Err(OdeError::InvalidTolerance { name, value });
        }
    }
    if tol.max_steps == 0 {
        return Err(OdeError::InvalidTolerance {
            name: "max_steps",
            value: 0.0,
        });
    }
    Ok(())
}
