use thiserror::Error;

/// Everything that can be wrong with a partitioning request. Each variant names the offending
/// row, column, value or parameter so the CLI can print it as a one-line error.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PartitionError {
    #[error("no feature rows: need at least one variation to partition")]
    Empty,
    #[error("feature matrix has zero columns")]
    NoColumns,
    #[error("feature data has {len} values, which is not {n} rows x {d} columns")]
    Shape { n: usize, d: usize, len: usize },
    #[error("row {row}, column {col}: value {value} is not finite")]
    NonFinite { row: usize, col: usize, value: f64 },
    #[error("unknown partition method '{0}' (expected random, kmeans, balanced-greedy or balanced-optimal)")]
    UnknownMethod(String),
    #[error("k must be at least 1")]
    ZeroK,
    #[error("k = {k} exceeds the number of rows ({n}); every group needs at least one variation")]
    KTooLarge { k: usize, n: usize },
    #[error("PCA dimension must be at least 1")]
    ZeroPcaDims,
    #[error("PCA to {dims} dimensions exceeds the feature dimension ({d})")]
    PcaExceedsDim { dims: usize, d: usize },
    #[error("PCA to {dims} dimensions needs at least {dims} rows, got {n}")]
    PcaExceedsRows { dims: usize, n: usize },
    #[error("row {row} has zero L2 norm and cannot be normalised (use --no-normalize, or drop the row)")]
    ZeroNorm { row: usize },
    #[error("{method} on {n} rows with k = {k} needs {n} x {k} (point, group) pairs, more than the {max} it takes (memory and time grow with n x k): lower k, or use kmeans or random")]
    TooManyPairs { n: usize, k: usize, method: &'static str, max: usize },
    #[error("n_init must be at least 1")]
    ZeroNInit,
    #[error("n_init = {n_init} restarts: at most {max}")]
    TooManyInits { n_init: usize, max: usize },
    #[error("{what} has {got} centroids of dimension {got_d}, expected {k} of dimension {d}")]
    CentroidShape { what: &'static str, got: usize, got_d: usize, k: usize, d: usize },
    #[error("internal error in the balanced assignment: {0}")]
    Internal(String),
}

pub type Result<T> = std::result::Result<T, PartitionError>;
