//! Pole lists: validation and the characteristic polynomial they define.

use super::ControlError;
use nalgebra::Complex;

/// A closed-loop eigenvalue.
pub type Pole = Complex<f64>;

/// Real poles as [`Pole`]s (the common case: `real_poles(&[-1.0, -3.0])`).
pub fn real_poles(poles: &[f64]) -> Vec<Pole> {
    poles.iter().map(|&p| Pole::new(p, 0.0)).collect()
}

/// Imaginary parts below this (relative) size count as real.
const REAL_TOL: f64 = 1e-12;
/// Conjugates must match to this relative accuracy.
const PAIR_TOL: f64 = 1e-9;

/// Checks that `poles` has `expected` finite entries whose complex members
/// come in conjugate pairs (repeated poles allowed).
pub fn validate_poles(poles: &[Pole], expected: usize) -> Result<(), ControlError> {
    if poles.len() != expected {
        return Err(ControlError::PoleCount {
            expected,
            got: poles.len(),
        });
    }
    if let Some(index) = poles
        .iter()
        .position(|p| !p.re.is_finite() || !p.im.is_finite())
    {
        return Err(ControlError::NonFinitePole { index });
    }
    let is_complex = |p: &Pole| p.im.abs() > REAL_TOL * (1.0 + p.norm());
    let mut used = vec![false; poles.len()];
    for i in 0..poles.len() {
        if used[i] || !is_complex(&poles[i]) {
            continue;
        }
        used[i] = true;
        let partner = (0..poles.len()).find(|&j| {
            !used[j] && (poles[j] - poles[i].conj()).norm() <= PAIR_TOL * (1.0 + poles[i].norm())
        });
        match partner {
            Some(j) => used[j] = true,
            None => {
                return Err(ControlError::UnpairedPole {
                    index: i,
                    re: poles[i].re,
                    im: poles[i].im,
                });
            }
        }
    }
    Ok(())
}

/// Coefficients (c₁, …, cₙ) of Π (s − pᵢ) = sⁿ + c₁ sⁿ⁻¹ + … + cₙ, after
/// [`validate_poles`] with `expected = poles.len()`.
pub fn characteristic_polynomial(poles: &[Pole]) -> Result<Vec<f64>, ControlError> {
    validate_poles(poles, poles.len())?;
    // Monic product, highest power first; imaginary parts cancel for
    // conjugate-closed sets (checked above), so the real part is the answer.
    let mut coeffs = vec![Pole::new(1.0, 0.0)];
    for p in poles {
        let mut next = coeffs.clone();
        next.push(Pole::new(0.0, 0.0));
        for (k, c) in coeffs.iter().enumerate() {
            next[k + 1] -= c * p;
        }
        coeffs = next;
    }
    Ok(coeffs[1..].iter().map(|c| c.re).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_polynomials() {
        assert_eq!(
            characteristic_polynomial(&real_poles(&[-4.0, -6.0])).unwrap(),
            vec![10.0, 24.0]
        );
        assert_eq!(
            characteristic_polynomial(&real_poles(&[-1.0, -3.0])).unwrap(),
            vec![4.0, 3.0]
        );
    }

    #[test]
    fn a_conjugate_pair_gives_a_real_quadratic() {
        let c = characteristic_polynomial(&[Pole::new(-1.0, 2.0), Pole::new(-1.0, -2.0)]).unwrap();
        assert_eq!(c, vec![2.0, 5.0]);
    }

    #[test]
    fn invalid_pole_sets_are_refused() {
        let pair = [Pole::new(-1.0, 2.0), Pole::new(-1.0, 2.0)];
        assert!(matches!(
            validate_poles(&pair, 2),
            Err(ControlError::UnpairedPole { index: 0, .. })
        ));
        assert!(matches!(
            validate_poles(&real_poles(&[-1.0]), 2),
            Err(ControlError::PoleCount { .. })
        ));
        assert!(matches!(
            validate_poles(&real_poles(&[-1.0, f64::NAN]), 2),
            Err(ControlError::NonFinitePole { index: 1 })
        ));
        // repeated conjugate pairs are fine
        let twice = [
            Pole::new(-1.0, 1.0),
            Pole::new(-1.0, -1.0),
            Pole::new(-1.0, 1.0),
            Pole::new(-1.0, -1.0),
        ];
        assert!(validate_poles(&twice, 4).is_ok());
    }
}
