//! The sampled plant/cloud loop: plant, cloud, transport, recording and reports.

#![warn(missing_docs)]

pub mod certify;
pub mod cloud;
pub mod command;
pub mod config;
pub mod error;
pub mod exchange;
pub mod fleet;
pub mod layout;
pub mod linearize;
#[cfg(feature = "net")]
pub mod net;
pub mod ode;
pub mod output;
pub mod params;
pub mod plan;
pub mod plant;
pub mod predict;
pub mod run;
pub mod session;
pub mod simulate;
pub mod transport;

pub use config::{LoopConfig, ObserverInit, Pace};
pub use error::LoopError;
pub use fleet::Fleet;
pub use plan::{CkksOptions, Design, FIT_MARGIN_BITS, Plan, PlanOptions, PublicGains, PublicPlan};
pub use simulate::{Mode, SimulateOptions, Simulation, run_plant, simulate, simulate_builtin};
