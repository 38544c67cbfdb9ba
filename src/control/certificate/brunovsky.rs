//! The block-diagonal Brunovsky model and the observer-based error matrix
//! `A_e` of Theorem 2, built from plain chain orders and gains so the
//! certificate does not depend on how the gains were designed.
//!
//! Error coordinates (see docs/certificate.md): `e = (x, ε)` with
//! `x = z − z_ref` (tracking error of the true Brunovsky state) and
//! `ε = z − ẑ` (estimation error). With `v = v_ref − K(ẑ − z_ref)`:
//! `ẋ = (A − BK)x + BKε`, `ε̇ = (A − LC)ε`, i.e. `A_e = [[A−BK, BK], [0, A−LC]]`
//! exactly as printed in the paper.

use nalgebra::DMatrix;

use super::CertError;
use crate::control::lyapunov::MAX_DIM;

/// The stacked chains `ż = Az + Bv`, `y = Cz` with gains `v = −Kz`, observer `L`.
#[derive(Debug, Clone)]
pub struct ChainSystem {
    /// Chain orders γᵢ.
    pub orders: Vec<usize>,
    /// n×n, upper shift within each chain.
    pub a: DMatrix<f64>,
    /// n×p, `e_last` of each chain.
    pub b: DMatrix<f64>,
    /// p×n, `e_first` of each chain.
    pub c: DMatrix<f64>,
    /// p×n feedback gain, block-diagonal rows `K_i`.
    pub k: DMatrix<f64>,
    /// n×p observer gain, block-diagonal columns `L_i`.
    pub l: DMatrix<f64>,
}

impl ChainSystem {
    /// Brunovsky state dimension n = Σγᵢ.
    pub fn state_dim(&self) -> usize {
        self.a.nrows()
    }

    /// Number of chains p (= flat outputs = flat inputs).
    pub fn chains(&self) -> usize {
        self.orders.len()
    }
}

/// Builds the stacked chain model. `k_gains[i][j]` multiplies `z_i^{(j)}` in
/// `v_i = −K_i z_i` (so `A_i − B_i K_i` has characteristic polynomial
/// `s^γ + k_γ s^{γ−1} + … + k_1`); `l_gains[i][j]` is the observer gain on
/// `z_i^{(j)}` (`A_i − L_i C_i` has `s^γ + l_1 s^{γ−1} + … + l_γ`).
pub fn chain_system(
    orders: &[usize],
    k_gains: &[Vec<f64>],
    l_gains: &[Vec<f64>],
) -> Result<ChainSystem, CertError> {
    if orders.is_empty() {
        return Err(CertError::NoChains);
    }
    for (which, gains) in [("K", k_gains), ("L", l_gains)] {
        if gains.len() != orders.len() {
            return Err(CertError::GainCount {
                which,
                expected: orders.len(),
                got: gains.len(),
            });
        }
    }
    let mut n = 0usize;
    for (chain, (&order, (ki, li))) in orders.iter().zip(k_gains.iter().zip(l_gains)).enumerate() {
        if order == 0 {
            return Err(CertError::ZeroOrder { chain });
        }
        for (which, g) in [("K", ki), ("L", li)] {
            if g.len() != order {
                return Err(CertError::GainLength {
                    chain,
                    which,
                    expected: order,
                    got: g.len(),
                });
            }
            if !g.iter().all(|x| x.is_finite()) {
                return Err(CertError::NonFinite { what: "gain" });
            }
        }
        n = n.saturating_add(order);
    }
    // The error system has 2n states and must fit the Lyapunov solver.
    if 2 * n > MAX_DIM {
        return Err(CertError::TooLarge {
            error_dim: 2 * n,
            max: MAX_DIM,
        });
    }
    let p = orders.len();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, p);
    let mut c = DMatrix::zeros(p, n);
    let mut k = DMatrix::zeros(p, n);
    let mut l = DMatrix::zeros(n, p);
    let mut start = 0;
    for (i, &order) in orders.iter().enumerate() {
        for j in 0..order {
            if j + 1 < order {
                a[(start + j, start + j + 1)] = 1.0;
            }
            k[(i, start + j)] = k_gains[i][j];
            l[(start + j, i)] = l_gains[i][j];
        }
        b[(start + order - 1, i)] = 1.0;
        c[(i, start)] = 1.0;
        start += order;
    }
    Ok(ChainSystem {
        orders: orders.to_vec(),
        a,
        b,
        c,
        k,
        l,
    })
}

/// `A_e = [[A − BK, BK], [0, A − LC]]` for `e = (z − z_ref, z − ẑ)`.
pub fn error_matrix(sys: &ChainSystem) -> DMatrix<f64> {
    let n = sys.state_dim();
    let bk = &sys.b * &sys.k;
    let mut ae = DMatrix::zeros(2 * n, 2 * n);
    ae.view_mut((0, 0), (n, n)).copy_from(&(&sys.a - &bk));
    ae.view_mut((0, n), (n, n)).copy_from(&bk);
    ae.view_mut((n, n), (n, n))
        .copy_from(&(&sys.a - &sys.l * &sys.c));
    ae
}
