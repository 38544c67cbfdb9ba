//! What a run leaves behind: the recorded trajectories (`trajectory.csv`),
//! `report.json`, the figures, latency percentiles and the progress bar.

pub mod figures;
pub mod latency;
pub mod plot;
pub mod progress;
pub mod record;
pub mod report;
