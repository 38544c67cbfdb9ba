//! The Brunovsky form: decoupled chains of integrators, one per flat output.
//!
//! A chain of order γ has state (z, ż, …, z^(γ−1)), input v = z^(γ) and output
//! z. Its A, B, C are 0/1 shifts, so the cloud code never multiplies by them
//! (paper, Remark 2); [`Chains::to_state_space`] builds them only for design
//! and certificates.

use super::ControlError;
use nalgebra::DMatrix;
use std::ops::Range;

/// The orders γᵢ of the chains; the stacked state is (z₁, ż₁, …, z₂, ż₂, …).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Chains {
    orders: Vec<usize>,
}

/// Matrices A (n×n), B (n×p), C (p×n) of a linear system, for design time.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
}

impl Chains {
    /// Chains of the given orders; refuses an empty list and order 0.
    pub fn new(orders: &[usize]) -> Result<Self, ControlError> {
        if orders.is_empty() {
            return Err(ControlError::NoChains);
        }
        if let Some(chain) = orders.iter().position(|&g| g == 0) {
            return Err(ControlError::ZeroOrder { chain });
        }
        Ok(Chains {
            orders: orders.to_vec(),
        })
    }

    /// The orders γᵢ.
    pub fn orders(&self) -> &[usize] {
        &self.orders
    }

    /// Number of chains p (= flat outputs = flat inputs).
    pub fn count(&self) -> usize {
        self.orders.len()
    }

    /// State dimension n = Σ γᵢ.
    pub fn dim(&self) -> usize {
        self.orders.iter().sum()
    }

    /// Where chain `i` sits in the stacked state (empty past the last chain).
    pub fn range(&self, i: usize) -> Range<usize> {
        let start: usize = self.orders.iter().take(i).sum();
        start..start + self.orders.get(i).copied().unwrap_or(0)
    }

    /// The stacked state cut into one slice per chain; refuses a wrong length.
    pub fn split<'a, T>(&self, stacked: &'a [T]) -> Result<Vec<&'a [T]>, ControlError> {
        if stacked.len() != self.dim() {
            return Err(ControlError::Dimension {
                what: "stacked Brunovsky state",
                expected: self.dim(),
                got: stacked.len(),
            });
        }
        Ok((0..self.count()).map(|i| &stacked[self.range(i)]).collect())
    }

    /// Block-diagonal A, B, C of all chains.
    pub fn to_state_space(&self) -> StateSpace {
        let (n, p) = (self.dim(), self.count());
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, p);
        let mut c = DMatrix::zeros(p, n);
        for i in 0..p {
            let r = self.range(i);
            for j in r.start..r.end - 1 {
                a[(j, j + 1)] = 1.0;
            }
            b[(r.end - 1, i)] = 1.0;
            c[(i, r.start)] = 1.0;
        }
        StateSpace { a, b, c }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unicycle_chains_give_the_papers_matrices() {
        let ss = Chains::new(&[2, 2]).unwrap().to_state_space();
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0., 1., 0., 0.,
            0., 0., 0., 0.,
            0., 0., 0., 1.,
            0., 0., 0., 0.]);
        let b = DMatrix::from_row_slice(4, 2, &[0., 0., 1., 0., 0., 0., 0., 1.]);
        let c = DMatrix::from_row_slice(2, 4, &[1., 0., 0., 0., 0., 0., 1., 0.]);
        assert_eq!((ss.a, ss.b, ss.c), (a, b, c));
    }

    #[test]
    fn bad_orders_and_lengths_are_refused() {
        assert_eq!(Chains::new(&[]), Err(ControlError::NoChains));
        assert_eq!(
            Chains::new(&[2, 0]),
            Err(ControlError::ZeroOrder { chain: 1 })
        );
        let chains = Chains::new(&[1, 3]).unwrap();
        assert_eq!(chains.range(1), 1..4);
        assert!(chains.split(&[0.0; 3]).is_err());
        assert_eq!(
            chains.split(&[1, 2, 3, 4]).unwrap(),
            vec![&[1][..], &[2, 3, 4][..]]
        );
    }
}
