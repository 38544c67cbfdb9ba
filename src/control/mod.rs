//! Control design and the cloud-side circuits: chains, gains, observer, feedback, integrators.

pub mod certificate;
pub mod lyapunov;
