//! What can be wrong with a suite of objects or a task config, as typed errors that name the
//! file, object, key or value (the CLI prints them as one line).

use super::urdf::LoadError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    #[error("suite version {0} does not exist (valid: 1, 2)")]
    UnknownVersion(u32),
    #[error("a generated suite has between 1 and {max} faucets, not {count}")]
    Size { count: usize, max: usize },
    /// Version 2 exists for the seed and size it was curated for.
    #[error("suite version 2 is curated for suite seed {curated_seed} and at most {curated_count} faucets, not seed {seed} with {count} (use version 1 for other suites)")]
    NotCurated { seed: u64, count: usize, curated_seed: u64, curated_count: usize },
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error("{id}: no switch joint to turn")]
    NoSwitch { id: String },
    /// The object loaded but cannot be simulated as it is.
    #[error("{id}: {error}")]
    Object { id: String, error: PlanError },
    /// A folder of objects or its metadata file.
    #[error("{}: {message}", path.display())]
    Folder { path: PathBuf, message: String },
}

/// Why a loaded object cannot be turned into rigid bodies and colliders.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("mesh '{mesh}' not loaded")]
    MeshNotLoaded { mesh: String },
    #[error("link '{link}': collision mesh '{mesh}' encloses no volume (flat or degenerate)")]
    NoVolume { link: String, mesh: String },
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("controller '{controller}' does not drive agent '{agent}' (valid: {valid})")]
    Controller { controller: String, agent: String, valid: String },
    #[error("unknown agent '{name}' (valid: {valid})")]
    UnknownAgent { name: String, valid: String },
    /// A `[task]` key with a value outside its range; `rule` says what it must be.
    #[error("{key} = {value} {rule}")]
    Value { key: &'static str, value: String, rule: String },
    /// A key that does not exist or a value of the wrong type.
    #[error("{0}")]
    Keys(String),
}
