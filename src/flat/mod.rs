//! Flat systems: the [`FlatSystem`] trait, reference trajectories, the
//! flatness self-check and the built-in systems (made with [`crate::flat_system!`]).

#![warn(missing_docs)]

pub mod brunovsky;
pub mod check;
pub mod error;
pub mod jet;
pub mod references;
pub mod system;
pub mod systems;

pub use brunovsky::brunovsky_state;
pub use check::SelfCheck;
pub use error::{FlatError, check_len};
pub use references::{Reference, ReferenceSample, Trajectory, WaypointError, Waypoints};
pub use system::{FlatSystem, SystemInfo};
