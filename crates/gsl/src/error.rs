//! The errors of gsl's own library code that callers match on, as one enum: a features file
//! that cannot be read (each message names the file, line and value) and a stdout that cannot
//! be written. Everything else in this crate is reported through `anyhow` with its context.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    // A features file (`feature_file`), named by its path.
    #[error("{path}: cannot read: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{path}: unsupported extension (expected .npy or .csv)")]
    Extension { path: PathBuf },
    #[error("{path}: no feature rows")]
    Empty { path: PathBuf },
    #[error("{path}: no feature columns")]
    NoColumns { path: PathBuf },
    #[error("{path}: line {line} has {got} fields, expected {expected} like line {first_line}")]
    Ragged { path: PathBuf, line: u64, got: usize, expected: usize, first_line: u64 },
    #[error("{path}: line {line}, column {column}: '{value}' is not a number")]
    NotNumber { path: PathBuf, line: u64, column: String, value: String },
    #[error("{path}: {place}: value {value} is not finite")]
    NonFinite { path: PathBuf, place: String, value: String },
    #[error("{path}: line {line}: empty id")]
    EmptyId { path: PathBuf, line: u64 },
    #[error("{path}: duplicate id '{id}' on lines {first} and {second}")]
    DuplicateId { path: PathBuf, id: String, first: u64, second: u64 },
    #[error("{path}: malformed CSV: {message}")]
    Csv { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Npy { path: PathBuf, message: String },
    #[error("{path} has no row for {id} (ids must match the suite's)")]
    MissingId { path: PathBuf, id: String },
    #[error("{path}: has {got} ids but the features have {expected} rows")]
    IdCount { path: PathBuf, got: usize, expected: usize },

    /// Stdout could not be written (`outln!`/`out!`; `main` exits non-zero with this line).
    #[error("cannot write to stdout: {0}")]
    Stdout(std::io::Error),
}
