//! The sampled plant/cloud loop: plant, cloud, transport, recording and reports.

pub mod ode;
pub mod record;
