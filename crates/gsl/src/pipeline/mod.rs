//! The GSL-PCD pipeline (the paper's sections 3–6) over a run directory:
//!
//! 1. `generalist`: PPO on all variations (budget or plateau);
//! 2. `eval`: per-variation success of the generalist, the paper's Table 1 statistics;
//! 3. `partition`: the variations below the median, point-cloud features, PCA, k groups;
//! 4. `specialist-K`: one PPO run per group from the generalist's weights, in parallel;
//! 5. `demos`: successful episodes of each variation's specialist (or of the generalist);
//! 6. `finetune`: PPO+DAPG on all variations from the generalist's weights;
//! 7. `final-eval`: per-variation success of the fine-tuned policy.
//!
//! Every phase writes into `phases/<name>/` and ends with a `DONE` marker; a phase without one
//! is (re)started, and a training phase resumes at its last checkpoint. Every file is written
//! to a temporary name and renamed, so a kill at any moment loses at most one update.

pub mod config;
pub mod experiment;
mod finetune;
pub mod layout;
pub mod lock;
mod partition;
pub mod progress;
pub mod records;
pub mod run;
pub mod slurm;
mod specialists;
pub mod stats;

pub use records::{
    specialists_mean, DemoProvenance, DemoRecord, EvalTable, PartitionRecord, RunSummary, SpecialistRecord,
    SuccessStats,
};
pub use run::{phases, Run};
