//! The sampled plant/cloud loop: plant, cloud, transport, recording and reports.

pub mod latency;
pub mod ode;
pub mod plot;
pub mod progress;
pub mod record;
pub mod report;
pub mod transport;
