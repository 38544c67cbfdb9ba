//! The cloud: one sample of the observer (14) and feedback (15) on the
//! Brunovsky chains, then the polynomial part of Ψ — generic over the
//! scalar, holding no secret.

use crate::control::{CloudGains, Gain};
use crate::flat::{FlatError, FlatSystem};
use crate::scalar::Scalar;

/// What the plant sends each sample, as values of the cloud's scalar.
pub struct Uplink<S> {
    /// Current estimate ẑ (stacked chains), refreshed by the plant.
    pub z_hat: Vec<S>,
    /// Measured flat outputs.
    pub y: Vec<S>,
    /// Reference Brunovsky state z_ref (stacked).
    pub z_ref: Vec<S>,
    /// Reference flat inputs v_ref.
    pub v_ref: Vec<S>,
    /// Plant-side features of Ψ.
    pub features: Vec<S>,
}

/// What the cloud answers.
pub struct Downlink<S> {
    /// ẑ at the next sample.
    pub z_hat: Vec<S>,
    /// The cloud outputs of Ψ (the plant input, or its polynomial part).
    pub input: Vec<S>,
}

/// Error of a cloud step, before the loop adds the time and mode.
#[derive(Debug)]
pub enum CloudError {
    /// Dimensions or gains inconsistent.
    Control(crate::control::ControlError),
    /// The cloud polynomial refused its arguments.
    Flat(FlatError),
}

/// One sample on the cloud: observer, feedback, cloud polynomial.
pub fn step<Sys: FlatSystem, S: Scalar, G: Gain<S>>(
    system: &Sys,
    gains: &CloudGains<G>,
    up: &Uplink<S>,
) -> Result<Downlink<S>, CloudError> {
    let sample = gains
        .sample(&up.z_hat, &up.y, &up.z_ref, &up.v_ref)
        .map_err(CloudError::Control)?;
    let input = system
        .cloud_input(&up.features, &sample.v)
        .map_err(CloudError::Flat)?;
    Ok(Downlink {
        z_hat: sample.z_hat,
        input,
    })
}
