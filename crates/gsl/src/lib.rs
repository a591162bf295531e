//! gsl: Generalist–Specialist Learning with point-cloud task partitioning (GSL-PCD).
//!
//! This crate holds the `gsl` command and what the pipeline needs beyond the algorithm crates:
//! `pipeline` (run directories, config, the phases, the experiment), `training` (the PPO loop,
//! evaluation, metrics), `features`, `report` (report.md and plots), `video`, and crash-safe
//! output (`fsio`).

#[macro_use]
pub mod stdout;
pub mod commands;
pub mod error;
pub use error::Error;
pub mod feature_file;
/// Feature extraction lives in its own crate (the Python package needs it without the CLI).
pub use gsl_features as features;
pub mod font;
pub mod fsio;
pub mod fuzz_targets;
pub mod percent;
pub mod pipeline;
pub mod report;
pub mod tensorboard;
pub mod training;
pub mod video;
