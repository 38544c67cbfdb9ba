//! The inputs of one sample's circuit, as values of the cloud's scalar
//! (the circuit itself is `Layout::cloud`).

use crate::flat::FlatError;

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

/// Error of a cloud step, before the loop adds the time and mode.
#[derive(Debug)]
pub enum CloudError {
    /// Dimensions or gains inconsistent.
    Control(crate::control::ControlError),
    /// The cloud polynomial refused its arguments.
    Flat(FlatError),
}
