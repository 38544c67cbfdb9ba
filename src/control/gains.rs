//! Gains of the chains from requested eigenvalues, through each chain's
//! characteristic polynomial (no matrix algebra needed on a chain).
//!
//! For a chain of order γ with sⁿ + c₁ sⁿ⁻¹ + … + c_γ:
//! A − BK is the companion matrix with last row −K, so K = (c_γ, …, c₁)
//! (the reversed coefficients); A − LC has first column −L, so
//! L = (c₁, …, c_γ). The paper: observer (−4, −6) → s² + 10s + 24 → L = (10, 24);
//! feedback (−1, −3) → s² + 4s + 3 → K = (3, 4).

use super::poles::{Pole, characteristic_polynomial, validate_poles};
use super::{Chains, ControlError};
use nalgebra::DMatrix;

/// Feedback row K (length γ) and observer column L (length γ) of one chain.
/// `G` is `f64` at design time; the plant may turn it into encrypted values.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainGains<G> {
    /// Feedback gain: ṽ = −K (ẑ − z_ref).
    pub k: Vec<G>,
    /// Observer gain: innovation weight L (y − ẑ₀).
    pub l: Vec<G>,
}

/// Requested eigenvalues of one chain: of A − BK and of A − LC.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainPoles {
    /// Eigenvalues of A − BK (tracking dynamics).
    pub feedback: Vec<Pole>,
    /// Eigenvalues of A − LC (observer dynamics).
    pub observer: Vec<Pole>,
}

impl ChainGains<f64> {
    /// K and L placing the eigenvalues of one chain of order `order`.
    pub fn from_poles(order: usize, poles: &ChainPoles) -> Result<Self, ControlError> {
        if order == 0 {
            return Err(ControlError::ZeroOrder { chain: 0 });
        }
        validate_poles(&poles.feedback, order)?;
        validate_poles(&poles.observer, order)?;
        let mut k = characteristic_polynomial(&poles.feedback)?;
        k.reverse();
        let l = characteristic_polynomial(&poles.observer)?;
        Ok(ChainGains { k, l })
    }
}

/// The gains of every chain of a Brunovsky form.
#[derive(Debug, Clone, PartialEq)]
pub struct Gains<G> {
    /// One entry per chain, in chain order.
    pub chains: Vec<ChainGains<G>>,
}

impl Gains<f64> {
    /// Gains with per-chain poles (`poles[i]` for chain i).
    pub fn per_chain(chains: &Chains, poles: &[ChainPoles]) -> Result<Self, ControlError> {
        if poles.len() != chains.count() {
            return Err(ControlError::Dimension {
                what: "pole sets (one per chain)",
                expected: chains.count(),
                got: poles.len(),
            });
        }
        let chains = chains
            .orders()
            .iter()
            .zip(poles)
            .map(|(&order, p)| ChainGains::from_poles(order, p))
            .collect::<Result<_, _>>()?;
        Ok(Gains { chains })
    }

    /// The same poles on every chain (the paper's choice); every chain must
    /// then have the order `feedback.len()`.
    pub fn uniform(chains: &Chains, poles: &ChainPoles) -> Result<Self, ControlError> {
        Gains::per_chain(chains, &vec![poles.clone(); chains.count()])
    }

    /// Block-diagonal K (p×n) for the design-time closed loop A − BK.
    pub fn k_matrix(&self) -> DMatrix<f64> {
        let (p, n) = (self.chains.len(), self.dim());
        let mut m = DMatrix::zeros(p, n);
        let mut col = 0;
        for (i, g) in self.chains.iter().enumerate() {
            for (j, k) in g.k.iter().enumerate() {
                m[(i, col + j)] = *k;
            }
            col += g.k.len();
        }
        m
    }

    /// Block-diagonal L (n×p) for the design-time observer A − LC.
    pub fn l_matrix(&self) -> DMatrix<f64> {
        let (p, n) = (self.chains.len(), self.dim());
        let mut m = DMatrix::zeros(n, p);
        let mut row = 0;
        for (i, g) in self.chains.iter().enumerate() {
            for (j, l) in g.l.iter().enumerate() {
                m[(row + j, i)] = *l;
            }
            row += g.l.len();
        }
        m
    }

    fn dim(&self) -> usize {
        self.chains.iter().map(|g| g.k.len()).sum()
    }
}

impl<G> Gains<G> {
    /// The same gains with every entry converted (e.g. encrypted by the plant).
    pub fn map<H>(&self, mut f: impl FnMut(&G) -> H) -> Gains<H> {
        Gains {
            chains: self
                .chains
                .iter()
                .map(|g| ChainGains {
                    k: g.k.iter().map(&mut f).collect(),
                    l: g.l.iter().map(&mut f).collect(),
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::poles::real_poles;
    use super::*;

    #[test]
    fn the_papers_gains() {
        let poles = ChainPoles {
            feedback: real_poles(&[-1.0, -3.0]),
            observer: real_poles(&[-4.0, -6.0]),
        };
        let g = ChainGains::from_poles(2, &poles).unwrap();
        assert_eq!(g.k, vec![3.0, 4.0]);
        assert_eq!(g.l, vec![10.0, 24.0]);
    }

    #[test]
    fn wrong_pole_counts_are_refused() {
        let poles = ChainPoles {
            feedback: real_poles(&[-1.0, -3.0]),
            observer: real_poles(&[-4.0]),
        };
        assert!(matches!(
            ChainGains::from_poles(2, &poles),
            Err(ControlError::PoleCount {
                expected: 2,
                got: 1
            })
        ));
        let chains = Chains::new(&[2, 3]).unwrap();
        let ok2 = ChainPoles {
            feedback: real_poles(&[-1.0, -3.0]),
            observer: real_poles(&[-4.0, -6.0]),
        };
        assert!(Gains::uniform(&chains, &ok2).is_err());
        assert!(Gains::per_chain(&chains, &[ok2]).is_err());
    }
}
