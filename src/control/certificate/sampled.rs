//! The sampled counterpart of Theorem 2: plant chains under zero-order hold
//! on `v`, the observer integrated on the cloud by one explicit Runge–Kutta
//! step per sample with `v` and `y` held, and the resulting linear error
//! recursion `e⁺ = A_d e + (noise) + (reference-driven terms)`.
//!
//! One RK step on `ẑ' = Fẑ + g` (F, g constant) is `ẑ⁺ = ẑ + T S(TF)(Fẑ + g)`
//! with `S` a polynomial fixed by the tableau (Euler `I`, RK4 `Σ_{k<4} (TF)^k/(k+1)!`).
//! With `Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{As}ds B`, `S = S(T(A−LC))`,
//! `R = I + TS(A−LC)`, `D = Φ − I − TSA`, `Δ = Γ − TSB`, and `e = (x, ε)`:
//!
//! `x⁺ = (Φ − ΓK)x + ΓKε + Γη_v + r`
//! `ε⁺ = (D − ΔK)x + (R + ΔK)ε + Δη_v − η_z − TSLη_y + D z_ref + Δ v_ref`
//!
//! where η_v, η_z, η_y are the errors on v, on the stored ẑ⁺ and on y, and
//! `r` is the mismatch of a reference whose `v_ref` is not constant over a
//! sample. As T → 0, `A_d = I + T A_e + O(T²)` and `D, Δ = O(T²)`.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::CertError;
use super::brunovsky::ChainSystem;

/// The explicit one-step scheme the cloud uses for the observer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Explicit Euler.
    Euler,
    /// Heun (explicit trapezoid, RK2).
    Heun,
    /// Classical fourth-order Runge–Kutta.
    Rk4,
    /// Any explicit tableau: `a` strictly lower triangular (s×s), weights `b` (s).
    Tableau {
        /// Stage coefficients aᵢⱼ.
        a: Vec<Vec<f64>>,
        /// Weights bᵢ.
        b: Vec<f64>,
    },
}

impl Integrator {
    fn tableau(&self) -> (Vec<Vec<f64>>, Vec<f64>) {
        match self {
            Integrator::Euler => (vec![vec![0.0]], vec![1.0]),
            Integrator::Heun => (vec![vec![0.0, 0.0], vec![1.0, 0.0]], vec![0.5, 0.5]),
            Integrator::Rk4 => (
                vec![
                    vec![0.0; 4],
                    vec![0.5, 0.0, 0.0, 0.0],
                    vec![0.0, 0.5, 0.0, 0.0],
                    vec![0.0, 0.0, 1.0, 0.0],
                ],
                vec![1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
            ),
            Integrator::Tableau { a, b } => (a.clone(), b.clone()),
        }
    }
}

/// `S` with `ẑ⁺ = ẑ + T S (Fẑ + g)` for one step of `integrator` on
/// `ẑ' = Fẑ + g`: stage i evaluates `M_i (Fẑ + g)` with
/// `M_i = I + T F Σ_{j<i} a_ij M_j`, and `S = Σ b_i M_i`.
pub fn increment_matrix(
    integrator: &Integrator,
    f: &DMatrix<f64>,
    period: f64,
) -> Result<DMatrix<f64>, CertError> {
    let (a, b) = integrator.tableau();
    let s = b.len();
    let explicit = s > 0
        && a.len() == s
        && a.iter().enumerate().all(|(i, row)| {
            row.len() == s
                && row[i..].iter().all(|&x| x == 0.0)
                && row.iter().all(|x| x.is_finite())
        })
        && b.iter().all(|x| x.is_finite());
    if !explicit {
        return Err(CertError::InvalidTableau);
    }
    let n = f.nrows();
    let tf = f * period;
    let mut stages: Vec<DMatrix<f64>> = Vec::with_capacity(s);
    let mut sum = DMatrix::zeros(n, n);
    for i in 0..s {
        let mut acc = DMatrix::zeros(n, n);
        for (j, m) in stages.iter().enumerate() {
            acc += m * a[i][j];
        }
        let mi = DMatrix::identity(n, n) + &tf * acc;
        sum += &mi * b[i];
        stages.push(mi);
    }
    Ok(sum)
}

/// Exact zero-order-hold discretization of the stacked chains:
/// `Φ = e^{AT}` (entries `T^k/k!` above the diagonal) and `Γ = ∫₀ᵀe^{As}ds B`.
pub fn zoh_chains(orders: &[usize], period: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n: usize = orders.iter().sum();
    let mut phi = DMatrix::zeros(n, n);
    let mut gamma = DMatrix::zeros(n, orders.len());
    let mut start = 0;
    for (i, &g) in orders.iter().enumerate() {
        for r in 0..g {
            for c in r..g {
                phi[(start + r, start + c)] = taylor(period, c - r);
            }
            gamma[(start + r, i)] = taylor(period, g - r);
        }
        start += g;
    }
    (phi, gamma)
}

/// `T^k / k!`.
fn taylor(t: f64, k: usize) -> f64 {
    (1..=k).fold(1.0, |acc, j| acc * t / j as f64)
}

/// The sampled error recursion and its input matrices.
#[derive(Debug, Clone)]
pub struct SampledErrorSystem {
    /// 2n×2n, `e_{k+1} = A_d e_k + …`.
    pub a_d: DMatrix<f64>,
    /// 2n×p gain of the error on v (control applied and used by the observer).
    pub gain_v: DMatrix<f64>,
    /// 2n×n gain of the error on the stored observer state ẑ⁺.
    pub gain_z: DMatrix<f64>,
    /// 2n×p gain of the error on the encrypted measurement y.
    pub gain_y: DMatrix<f64>,
    /// 2n×(n+p) gain of `(z_ref(t_k), v_ref(t_k))`: the cloud integrator's
    /// model mismatch; zero iff the scheme reproduces the ZOH exactly.
    pub gain_reference: DMatrix<f64>,
}

/// Builds the sampled error system for period `period` and the cloud's `integrator`.
pub fn sampled_error_system(
    sys: &ChainSystem,
    period: f64,
    integrator: &Integrator,
) -> Result<SampledErrorSystem, CertError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(CertError::InvalidParameter {
            what: "period",
            value: period,
        });
    }
    let n = sys.state_dim();
    let p = sys.chains();
    let (phi, gamma) = zoh_chains(&sys.orders, period);
    let f = &sys.a - &sys.l * &sys.c;
    let ts = increment_matrix(integrator, &f, period)? * period;
    let eye = DMatrix::<f64>::identity(n, n);
    let r = &eye + &ts * &f;
    let d = &phi - &eye - &ts * &sys.a;
    let delta = &gamma - &ts * &sys.b;
    let gk = &gamma * &sys.k;
    let dk = &delta * &sys.k;
    let mut a_d = DMatrix::zeros(2 * n, 2 * n);
    a_d.view_mut((0, 0), (n, n)).copy_from(&(&phi - &gk));
    a_d.view_mut((0, n), (n, n)).copy_from(&gk);
    a_d.view_mut((n, 0), (n, n)).copy_from(&(&d - &dk));
    a_d.view_mut((n, n), (n, n)).copy_from(&(&r + &dk));
    let stack = |top: DMatrix<f64>, bottom: DMatrix<f64>| {
        let mut m = DMatrix::zeros(2 * n, top.ncols());
        m.view_mut((0, 0), (n, top.ncols())).copy_from(&top);
        m.view_mut((n, 0), (n, bottom.ncols())).copy_from(&bottom);
        m
    };
    let gain_v = stack(gamma.clone(), delta.clone());
    let gain_z = stack(DMatrix::zeros(n, n), -&eye);
    let gain_y = stack(DMatrix::zeros(n, p), -(&ts * &sys.l));
    let mut reference = DMatrix::zeros(n, n + p);
    reference.view_mut((0, 0), (n, n)).copy_from(&d);
    reference.view_mut((0, n), (n, p)).copy_from(&delta);
    let gain_reference = stack(DMatrix::zeros(n, n + p), reference);
    Ok(SampledErrorSystem {
        a_d,
        gain_v,
        gain_z,
        gain_y,
        gain_reference,
    })
}

/// Bound on the ZOH mismatch `r` of a reference with `‖v̇_ref‖₂ ≤ rate`:
/// `‖r‖ ≤ rate · T²/2 · max_i ‖(1, T, …, T^{γᵢ−1}/(γᵢ−1)!)‖₂`.
pub fn reference_hold_mismatch(orders: &[usize], period: f64, rate: f64) -> f64 {
    let worst = orders
        .iter()
        .map(|&g| {
            (0..g)
                .map(|k| taylor(period, k).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    rate * period * period / 2.0 * worst
}

/// Discrete Lyapunov ultimate bound for `e⁺ = A_d e + w`, `‖w‖ ≤ δ_d`, with
/// `A_dᵀPA_d − P = −I`: in the P-norm `‖A_d e‖_P ≤ ρ‖e‖_P`,
/// `ρ = √(1 − 1/λ_P⁺)`, so `‖e‖ → ≤ √(λ_P⁺/λ_P⁻) δ_d / (1 − ρ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DiscreteLyapunovBound {
    /// P-norm contraction factor ρ per sample.
    pub contraction: f64,
    /// Ultimate radius in the Euclidean norm.
    pub radius: f64,
    /// Samples after which `‖e_k‖ ≤ (1 + margin)·radius`; `None` if the
    /// radius is zero (δ_d = 0) and the start is not at the origin.
    pub samples_to_enter: Option<u64>,
}

/// Evaluates [`DiscreteLyapunovBound`]; `margin` > 0 is the allowance for the free response.
pub fn discrete_lyapunov_bound(
    lambda_min: f64,
    lambda_max: f64,
    delta_d: f64,
    e0: f64,
    margin: f64,
) -> Result<DiscreteLyapunovBound, CertError> {
    if !(lambda_min > 0.0 && lambda_max >= 1.0 && lambda_max.is_finite()) {
        // A_dᵀPA_d − P = −I forces P ⪰ I, so λ_P⁺ ≥ 1 for a genuine solution.
        return Err(CertError::NotPositiveDefinite { lambda_min });
    }
    let contraction = (1.0 - 1.0 / lambda_max).max(0.0).sqrt();
    let k = (lambda_max / lambda_min).sqrt();
    let radius = k * delta_d / (1.0 - contraction);
    // ‖e_k‖ ≤ k ρ^k ‖e0‖ + radius; enter when k ρ^k ‖e0‖ ≤ margin·radius.
    let start = k * e0;
    let allowance = margin * radius;
    let samples_to_enter = if start <= allowance {
        Some(0)
    } else if allowance == 0.0 {
        None
    } else if contraction == 0.0 {
        Some(1)
    } else {
        // Finite and positive: both logarithms are negative here.
        Some(((allowance / start).ln() / contraction.ln()).ceil() as u64)
    };
    Ok(DiscreteLyapunovBound {
        contraction,
        radius,
        samples_to_enter,
    })
}
