//! What a run leaves behind: the recorded trajectories (`trajectory.csv`),
//! `report.json`, the figures (feature `plots`), latency percentiles and the
//! progress bar (drawn with feature `cli`).

#[cfg(feature = "plots")]
pub mod figures;
pub mod latency;
#[cfg(feature = "plots")]
pub mod plot;
pub mod progress;
pub mod record;
pub mod report;
