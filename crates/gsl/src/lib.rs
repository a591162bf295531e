//! gsl: Generalist–Specialist Learning with point-cloud task partitioning (GSL-PCD).
//!
//! This crate holds the `gsl` command and what the pipeline needs beyond the algorithm crates:
//! feature files, crash-safe output, and (to come) run directories, config, reports.

#[macro_use]
pub mod stdout;
pub mod commands;
pub mod feature_file;
pub mod features;
pub mod fsio;
pub mod fuzz_targets;
pub mod pipeline;
pub mod report;
pub mod tensorboard;
pub mod training;
pub mod video;
