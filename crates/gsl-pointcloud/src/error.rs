//! The crate's one error type: geometry input and output (meshes, point clouds, their files)
//! and the networks' weights files.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum GeometryError {
    #[error("{path}: cannot read: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: unsupported file type (meshes: .obj .ply .stl; point clouds: .ply .npy .xyz)")]
    Extension { path: PathBuf },
    #[error("{path}: a PLY without faces is a point cloud, not a mesh")]
    NoFaces { path: PathBuf },
    #[error("{what}: empty (no triangles or no points)")]
    Empty { what: String },
    #[error("{what}: vertex {index} is not finite ({value:?})")]
    NonFinite { what: String, index: usize, value: [f32; 3] },
    #[error("{what}: face {face} refers to vertex {index}, but there are only {count}")]
    BadIndex { what: String, face: usize, index: u32, count: usize },
    #[error("{what}: total surface area is zero, nothing to sample")]
    ZeroArea { what: String },
    #[error("{what}: {got} points, but at least {need} are needed")]
    TooFewPoints { what: String, got: usize, need: usize },
    /// Bytes that are not a valid file of their format (`.npy`, a PLY header), read before
    /// anyone knows the file's name: the caller adds it.
    #[error("{message}")]
    Format { message: String },
    /// A network's weights file (safetensors) cannot be read or parsed.
    #[error("{path}: cannot read weights: {message}")]
    WeightsRead { path: PathBuf, message: String },
    #[error("{path}: missing tensor '{name}'")]
    MissingTensor { path: PathBuf, name: String },
    #[error("{path}: tensor '{name}' has shape {got:?}, expected {expected}")]
    TensorShape { path: PathBuf, name: String, got: Vec<usize>, expected: String },
    #[error("cannot write {path}: {message}")]
    Write { path: PathBuf, message: String },
}
