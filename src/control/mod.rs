//! Control design and the cloud-side circuits: chains, gains, observer,
//! feedback, integrators.
//!
//! Design time (clear, `f64`, nalgebra): [`Chains`], [`poles`], [`gains`],
//! [`design`]. Cloud (generic over [`crate::scalar::Scalar`]): [`observer`]
//! (equations (14)–(15)) and [`integrators`] (one sample).

#![warn(missing_docs)]

pub mod brunovsky;
pub mod certificate;
pub mod design;
pub mod error;
pub mod gains;
pub mod integrators;
pub mod lyapunov;
pub mod observer;
pub mod poles;

pub use brunovsky::{Chains, StateSpace};
pub use design::{Lqr, acker, eig, lqr, place};
pub use error::ControlError;
pub use gains::{ChainGains, ChainPoles, Gains};
pub use integrators::{CloudGains, Integrator, Sample, StepGains, chain_sample};
pub use observer::{Gain, Secret, feedback, observer_rhs};
pub use poles::{Pole, characteristic_polynomial, real_poles, validate_poles};
