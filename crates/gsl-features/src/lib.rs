//! gsl-features: one vector per object from its point cloud (sample the surface,
//! normalise, farthest-point sample, encode), as `gsl features`, the pipeline's partition phase,
//! the report's plots, `gsl bench` and the Python package all compute it.

use gsl_pointcloud::descriptor::shape_histogram;
use gsl_pointcloud::{load_points, sample_surface, GeometryError, Mesh, Point};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Why features could not be computed; each message names the object, folder or value.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    #[error("cannot read {}: {error}", path.display())]
    ReadDir { path: PathBuf, error: std::io::Error },
    #[error("{}: no objects (URDF folders, .obj/.ply/.stl meshes or .npy/.xyz/.ply clouds)", .0.display())]
    NoObjects(PathBuf),
    #[error(transparent)]
    Object(#[from] gsl_env::Error),
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error("unknown encoder '{0}' (valid: pointnet2, shape-hist)")]
    UnknownEncoder(String),
    #[error("--points {0}: between 16 and 1,000,000 points are sampled per object")]
    Points(usize),
    #[error("{name}: {error}")]
    InObject { name: String, error: GeometryError },
    #[error("{name}: {n} points, at least 3 are needed")]
    TooFewPoints { name: String, n: usize },
}

pub type Result<T, E = FeatureError> = std::result::Result<T, E>;

/// How an object's point cloud becomes a feature vector (`--encoder`, `[partition] encoder`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Encoder {
    /// PointNet++ SSG: our weights pre-trained on the procedural corpus (`gsl pretrain-encoder`),
    /// or --weights FILE.
    #[default]
    Pointnet2,
    /// Shape-distribution histograms (D1, D2, D3, A3) and covariance eigenvalue shares.
    ShapeHist,
}

impl Encoder {
    /// The name reports and progress lines use.
    pub fn display_name(self) -> &'static str {
        match self {
            Encoder::Pointnet2 => "PointNet++",
            Encoder::ShapeHist => "shape-histogram",
        }
    }
}

impl std::str::FromStr for Encoder {
    type Err = FeatureError;
    fn from_str(s: &str) -> std::result::Result<Encoder, FeatureError> {
        match s {
            "pointnet2" => Ok(Encoder::Pointnet2),
            "shape-hist" => Ok(Encoder::ShapeHist),
            _ => Err(FeatureError::UnknownEncoder(s.into())),
        }
    }
}

/// One object's geometry: a surface to sample or a ready point cloud.
pub enum Geometry {
    Surface(Mesh),
    Cloud(Vec<Point>),
}

/// The surface of an articulated object (all links at rest), as the point-cloud crate's mesh.
pub fn object_surface(obj: &gsl_env::faucet::ArticulatedObject) -> Mesh {
    let m = gsl_env::faucet::surface_mesh(obj);
    Mesh { vertices: m.vertices, triangles: m.triangles }
}

/// Every variation of a suite as a surface to sample, by id.
pub fn suite_objects(suite: &gsl_env::faucet::FaucetSuite) -> Vec<(String, Geometry)> {
    suite.variations.iter().map(|v| (v.id.clone(), Geometry::Surface(object_surface(&v.object)))).collect()
}

/// Objects of a folder: URDF object folders, mesh files and point-cloud files, by name.
pub fn objects_in(dir: &Path) -> Result<Vec<(String, Geometry)>> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|error| FeatureError::ReadDir { path: dir.to_path_buf(), error })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    let mut out = Vec::new();
    for p in entries {
        let name = p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if p.is_dir() {
            if gsl_env::faucet::urdf::urdf_path(&p).is_some() {
                let obj = gsl_env::faucet::urdf::load(&p)?;
                out.push((name, Geometry::Surface(object_surface(&obj))));
            }
            continue;
        }
        match p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("obj") | Some("stl") => out.push((name, Geometry::Surface(Mesh::load(&p)?))),
            // A PLY with faces is a mesh (and a bad face an error); without faces, a cloud.
            Some("ply") => match Mesh::load(&p) {
                Ok(m) => out.push((name, Geometry::Surface(m))),
                Err(gsl_pointcloud::GeometryError::NoFaces { .. }) => {
                    out.push((name, Geometry::Cloud(load_points(&p)?)))
                }
                Err(e) => return Err(e.into()),
            },
            Some("npy") | Some("xyz") => out.push((name, Geometry::Cloud(load_points(&p)?))),
            _ => {}
        }
    }
    if out.is_empty() {
        return Err(FeatureError::NoObjects(dir.to_path_buf()));
    }
    Ok(out)
}

/// Features of every object, in order (objects in parallel, each seeded by its index).
pub fn compute(
    objects: &[(String, Geometry)],
    encoder: Encoder,
    weights: Option<&Path>,
    points: usize,
    seed: u64,
) -> Result<Vec<Vec<f32>>> {
    let net = match (encoder, weights) {
        (Encoder::Pointnet2, Some(w)) => Some(gsl_pointcloud::pointnet2::PointNet2::load(w)?),
        (Encoder::Pointnet2, None) => Some(gsl_pointcloud::pointnet2::PointNet2::builtin()),
        (Encoder::ShapeHist, _) => None,
    };
    if !(16..=1_000_000).contains(&points) {
        return Err(FeatureError::Points(points));
    }
    objects
        .par_iter()
        .enumerate()
        .map(|(i, (name, g))| {
            let s = gsl_seed::derive(seed, "object-sample", i as u64);
            let cloud = match g {
                Geometry::Surface(m) => sample_surface(m, points, s)
                    .map_err(|error| FeatureError::InObject { name: name.clone(), error })?,
                Geometry::Cloud(c) => c.clone(),
            };
            if cloud.len() < 3 {
                return Err(FeatureError::TooFewPoints { name: name.clone(), n: cloud.len() });
            }
            match &net {
                None => Ok(shape_histogram(&cloud, s)),
                Some(net) => {
                    let mut cloud = cloud;
                    gsl_pointcloud::normalize_unit_sphere(&mut cloud);
                    let input: Vec<Point> = gsl_pointcloud::farthest_point_sample(&cloud, net.input_points)
                        .iter()
                        .map(|&i| cloud[i])
                        .collect();
                    net.encode(&input).map_err(|error| FeatureError::InObject { name: name.clone(), error })
                }
            }
        })
        .collect()
}
