//! Everything that can go wrong in gsl-rl, as one enum: a setting out of range, a step of the
//! environment, an update that diverged, a checkpoint or a demonstration file. Each message
//! names the key and value, or the file.

use gsl_env_api::EnvError;
use std::fmt::Display;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A learner's setting out of range (the same shape as `gsl_env`'s `Error::Value`; callers
    /// prefix the config section).
    #[error("{key} = {value} {rule}")]
    Config {
        key: &'static str,
        /// The value as written in a config file.
        value: String,
        /// What the value must be.
        rule: String,
    },
    /// [`crate::Ppo::new`] given a config that [`crate::PpoConfig::validate`] refuses (a
    /// [`Error::Config`]).
    #[error("invalid PPO config: {0}")]
    PpoConfig(Box<Error>),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(
        "update {update}: the loss became {value} (not finite); stopping before the parameters are touched"
    )]
    NonFinite { update: u64, value: f32 },

    // A checkpoint folder (`path`: the file).
    #[error("{path}: no checkpoint here ({error})")]
    Missing { path: PathBuf, error: std::io::Error },
    #[error("{path}: corrupt checkpoint: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("{path}: tensor '{name}' has shape {got:?}, expected {expected:?}")]
    Shape { path: PathBuf, name: String, got: Vec<usize>, expected: Vec<usize> },
    /// A resume whose checkpoint another config or seed made (`key` = the checkpoint's value,
    /// where the run's config has `config`).
    #[error("{path}: the checkpoint was trained with {key} = {checkpoint}, but this run asks for {key} = {config} (its config, or `--seed`); resume with what made it, or start afresh in a new directory")]
    NotMadeBy { path: PathBuf, key: String, checkpoint: String, config: String },
    #[error("{path}: checkpoint is for observations of size {ckpt_obs} and actions of size {ckpt_act}, but the environment has {env_obs} and {env_act}")]
    Dims { path: PathBuf, ckpt_obs: usize, ckpt_act: usize, env_obs: usize, env_act: usize },

    // A demonstration file.
    #[error("{path}: the demonstration set is empty")]
    NoDemos { path: PathBuf },
    #[error("{path}: cannot read demonstrations: {message}")]
    DemoRead { path: PathBuf, message: String },

    /// Writing a checkpoint or a demonstration file failed.
    #[error("cannot write {path}: {error}")]
    Write { path: PathBuf, error: std::io::Error },
}

/// `Ok` when `ok`, else the [`Error::Config`] for `key = value` and its `rule`.
pub(crate) fn require(ok: bool, key: &'static str, value: impl Display, rule: &str) -> Result<(), Error> {
    if ok {
        Ok(())
    } else {
        Err(Error::Config { key, value: value.to_string(), rule: rule.to_string() })
    }
}
