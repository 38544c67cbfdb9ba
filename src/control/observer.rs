//! The cloud-side circuit on one chain, generic over the scalar: the
//! Luenberger observer (14) and the feedback (15). A, B, C are shifts, so
//! they appear as indexing, never as multiplications (Remark 2).

use super::ControlError;
use crate::scalar::Scalar;
use std::fmt::Debug;

/// A gain the cloud multiplies by: a plain constant (`f64`, known to the
/// cloud) or a [`Secret`] value of the cloud's scalar type (a ciphertext).
pub trait Gain<S: Scalar>: Clone + Debug {
    /// x · g.
    fn times(&self, x: &S) -> S;
    /// Σ gᵢ · xᵢ, with one rescale for the whole sum on ciphertexts.
    fn dot(gains: &[Self], xs: &[&S]) -> S;
}

/// A gain carried as a value of the cloud's scalar type `S` (encrypted when
/// `S` is a ciphertext). A wrapper, so that `f64` gains and `S` gains stay
/// distinct types even when `S = f64`.
#[derive(Debug, Clone, PartialEq)]
pub struct Secret<S>(pub S);

/// A gain held as a secret value is as public as that value (a ciphertext).
impl<S: crate::ckks::CloudHeld> crate::ckks::public::sealed::Sealed for Secret<S> {}
impl<S: crate::ckks::CloudHeld> crate::ckks::CloudHeld for Secret<S> {}

impl<S: Scalar> Gain<S> for f64 {
    fn times(&self, x: &S) -> S {
        x.clone() * *self
    }
    fn dot(gains: &[Self], xs: &[&S]) -> S {
        S::dot_const(gains, xs)
    }
}

impl<S: Scalar> Gain<S> for Secret<S> {
    fn times(&self, x: &S) -> S {
        x.clone() * &self.0
    }
    fn dot(gains: &[Self], xs: &[&S]) -> S {
        let g: Vec<&S> = gains.iter().map(|g| &g.0).collect();
        S::dot(&g, xs)
    }
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), ControlError> {
    if expected == got {
        Ok(())
    } else {
        Err(ControlError::Dimension {
            what,
            expected,
            got,
        })
    }
}

/// s·A w + B u + l·ε on one chain (u = None means no input term). With
/// s = 1, u = v, l = L, ε = y − ẑ₀ this is (14); the integrators use it with
/// the step constants and T folded into l. A shift of exactly 1 is not
/// multiplied (on ciphertexts it would cost a level for nothing).
pub(crate) fn shift_and_inject<S: Scalar, G: Gain<S>>(
    w: &[S],
    shift: f64,
    input: Option<S>,
    l: &[G],
    innovation: &S,
) -> Vec<S> {
    let mut input = input;
    (0..w.len())
        .map(|j| {
            let drift = match w.get(j + 1) {
                Some(next) if shift == 1.0 => Some(next.clone()),
                Some(next) => Some(next.clone() * shift),
                None => input.take(),
            };
            let injection = l[j].times(innovation);
            match drift {
                Some(d) => d + injection,
                None => injection,
            }
        })
        .collect()
}

/// Right-hand side of the observer (14) on one chain:
/// ż̂ = A ẑ + B v + L (y − ẑ₀).
pub fn observer_rhs<S: Scalar, G: Gain<S>>(
    z_hat: &[S],
    y: &S,
    v: &S,
    l: &[G],
) -> Result<Vec<S>, ControlError> {
    check_len("observer gain L", z_hat.len(), l.len())?;
    let innovation = y.clone() - z_hat.first().ok_or(ControlError::ZeroOrder { chain: 0 })?;
    Ok(shift_and_inject(
        z_hat,
        1.0,
        Some(v.clone()),
        l,
        &innovation,
    ))
}

/// The feedback (15) on one chain: v = v_ref − K (ẑ − z_ref).
pub fn feedback<S: Scalar, G: Gain<S>>(
    z_hat: &[S],
    z_ref: &[S],
    v_ref: &S,
    k: &[G],
) -> Result<S, ControlError> {
    check_len("feedback gain K", z_hat.len(), k.len())?;
    check_len("reference z_ref", z_hat.len(), z_ref.len())?;
    let error: Vec<S> = z_hat
        .iter()
        .zip(z_ref)
        .map(|(z, r)| z.clone() - r)
        .collect();
    let refs: Vec<&S> = error.iter().collect();
    Ok(v_ref.clone() - G::dot(k, &refs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observer_and_feedback_read_like_14_and_15() {
        // ẑ = (1, 2), y = 1.5, v = 0.25, L = (10, 24):
        // ż̂ = (2 + 10·0.5, 0.25 + 24·0.5)
        let rhs = observer_rhs(&[1.0, 2.0], &1.5, &0.25, &[10.0, 24.0]).unwrap();
        assert_eq!(rhs, vec![7.0, 12.25]);
        // Same with gains held as scalar values.
        let secret = [Secret(10.0), Secret(24.0)];
        assert_eq!(
            observer_rhs(&[1.0, 2.0], &1.5, &0.25, &secret).unwrap(),
            rhs
        );
        // v = v_ref − K (ẑ − z_ref) = 1 − (3·1 + 4·1)
        let v = feedback(&[1.0, 2.0], &[0.0, 1.0], &1.0, &[3.0, 4.0]).unwrap();
        assert_eq!(v, -6.0);
    }

    #[test]
    fn shapes_are_checked() {
        assert!(observer_rhs(&[1.0, 2.0], &0.0, &0.0, &[1.0]).is_err());
        assert!(feedback(&[1.0, 2.0], &[0.0], &0.0, &[1.0, 2.0]).is_err());
        assert!(observer_rhs::<f64, f64>(&[], &0.0, &0.0, &[]).is_err());
    }
}
