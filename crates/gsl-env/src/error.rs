//! Everything that can be wrong with gsl-env's input, as one enum: a suite or a folder of
//! objects, a URDF and its meshes, an OBJ file, a task config. Each message names the file,
//! object, key or value, and reads as one line (the CLI prints it so).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    // A suite of objects.
    #[error("suite version {0} does not exist (valid: 1, 2)")]
    UnknownVersion(u32),
    #[error("a generated suite has between 1 and {max} faucets, not {count}")]
    SuiteSize { count: usize, max: usize },
    /// Version 2 exists for the seed and size it was curated for.
    #[error("suite version 2 is curated for suite seed {curated_seed} and at most {curated_count} faucets, not seed {seed} with {count} (use version 1 for other suites)")]
    NotCurated { seed: u64, count: usize, curated_seed: u64, curated_count: usize },
    #[error("{id}: no switch joint to turn")]
    NoSwitch { id: String },
    /// The object loaded but cannot be simulated as it is (a [`Error::MeshNotLoaded`] or
    /// [`Error::NoVolume`]).
    #[error("{id}: {error}")]
    Object { id: String, error: Box<Error> },
    /// A folder of objects or its metadata file.
    #[error("{}: {message}", path.display())]
    Folder { path: PathBuf, message: String },

    // An object that cannot be turned into rigid bodies and colliders.
    #[error("mesh '{mesh}' not loaded")]
    MeshNotLoaded { mesh: String },
    #[error("link '{link}': collision mesh '{mesh}' encloses no volume (flat or degenerate)")]
    NoVolume { link: String, mesh: String },

    // A URDF folder (`path`: the file).
    #[error("{path}: cannot read: {error}")]
    Io { path: PathBuf, error: String },
    #[error("{path}: {message}")]
    Semantics { path: PathBuf, message: String },
    #[error("{path}: link '{link}': mesh '{mesh}' is outside the object's folder (absolute, or through '..' or a link): refused")]
    MeshOutside { path: PathBuf, link: String, mesh: String },
    #[error("{path}: not a valid URDF: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: link '{link}': mesh '{mesh}' not found ({error})")]
    MissingMesh { path: PathBuf, link: String, mesh: String, error: String },
    #[error("{path}: link '{link}': mesh '{mesh}': {message}")]
    BadMesh { path: PathBuf, link: String, mesh: String, message: String },
    #[error("{path}: joint '{joint}' is a revolute switch with no range (missing <limit>, or lower = upper); a switch needs a range to turn through (or type continuous)")]
    NoLimits { path: PathBuf, joint: String },
    #[error("{path}: joint '{joint}': limits [{lower}, {upper}] are not a finite range with lower < upper")]
    BadLimits { path: PathBuf, joint: String, lower: f64, upper: f64 },
    #[error("{path}: joint '{joint}': axis {axis:?} is not a finite non-zero vector")]
    BadAxis { path: PathBuf, joint: String, axis: [f64; 3] },
    #[error("{path}: joint '{joint}' is of type {kind}; revolute, continuous, prismatic and fixed joints are supported")]
    UnsupportedJoint { path: PathBuf, joint: String, kind: String },
    #[error("{path}: joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink { path: PathBuf, joint: String, link: String },
    #[error("{path}: {message}")]
    Structure { path: PathBuf, message: String },
    #[error("{path}: link '{link}': {message}")]
    BadShape { path: PathBuf, link: String, message: String },

    /// A mesh reader's answer (the urdf loader names the link and mesh around it): the path
    /// leaves the object's folder.
    #[error("outside the object's folder")]
    MeshRefused,
    /// A mesh reader's answer: reading failed (a file's error, or an in-memory suite's), as is.
    #[error("{0}")]
    MeshRead(Box<dyn std::error::Error + Send + Sync>),

    /// URDF text that is not well-formed or misses what the format requires (`line`: 1-based).
    #[error("line {line}: {message}")]
    Xml { line: usize, message: String },

    /// An OBJ vertex or face line that cannot be read (`line` is 1-based).
    #[error("line {line}: {message}")]
    ObjLine { line: usize, message: String },
    #[error("no faces")]
    ObjNoFaces,

    // A task config.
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
