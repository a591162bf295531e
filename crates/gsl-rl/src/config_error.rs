//! A learner's setting out of range, as a typed error naming the key and the value (the same
//! shape as `gsl_env`'s `TaskError::Value`; callers prefix the config section).

use std::fmt::Display;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value} {rule}")]
pub struct ConfigError {
    pub key: &'static str,
    /// The value as written in a config file.
    pub value: String,
    /// What the value must be.
    pub rule: String,
}

/// `Ok` when `ok`, else the error for `key = value` and its `rule`.
pub(crate) fn require(
    ok: bool,
    key: &'static str,
    value: impl Display,
    rule: &str,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError { key, value: value.to_string(), rule: rule.to_string() })
    }
}
