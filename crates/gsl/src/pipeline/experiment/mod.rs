//! `gsl experiment`: the paper's comparison of task partitions (its Tables 2 and 3) with the
//! controls it lacks, as a paired design. Every seed has its own generalist, evaluation and
//! selection (`seeds/seed-<s>/shared/`); every arm of that seed is a run of its own
//! (`seeds/seed-<s>/arms/<arm>/`) that starts from copies of those two phases, so within a seed
//! the arms differ only in what they do with the selected variations. Each finished generalist
//! and arm writes a small result file under `results/` (the part worth committing); the tables
//! are built from those files alone, so an experiment spread over several sessions can be
//! assembled from committed copies (`gsl experiment --tables-from DIR`).

mod arms;
mod markdown;
mod records;
mod summary;

pub use arms::run_experiment;
pub use markdown::markdown;
pub use records::*;
pub use summary::{read_results, summarise, write_tables};
