//! `gsl features`: one feature vector per object, from its point cloud, for `gsl partition`.

use super::env::SuiteArgs;
use crate::feature_file::{ids_csv_bytes, ids_sidecar, npy_bytes};
use crate::fsio::write_atomic;
use anyhow::{bail, Context, Result};
use gsl_pointcloud::descriptor::shape_histogram;
use gsl_pointcloud::{load_points, sample_surface, Mesh, Point};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Encoder {
    /// Shape-distribution histograms (D1, D2, D3, A3) and covariance eigenvalue shares.
    ShapeHist,
    /// PointNet++ SSG: our weights pre-trained on the procedural corpus, or --weights FILE.
    Pointnet2,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SuiteName {
    Faucet,
}

#[derive(Debug, clap::Args)]
pub struct FeaturesArgs {
    /// The built-in suite (or use --objects DIR).
    #[arg(long, value_enum)]
    pub suite: Option<SuiteName>,
    #[command(flatten)]
    pub objects: SuiteArgs,
    #[arg(long, value_enum, default_value = "pointnet2")]
    pub encoder: Encoder,
    /// Encoder weights (safetensors), for pointnet2.
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,
    /// Points sampled from each surface.
    #[arg(long, default_value_t = 10_000)]
    pub points: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Feature matrix (.npy); the ids go beside it as <stem>.ids.csv.
    #[arg(long, value_name = "FILE.npy")]
    pub out: PathBuf,
    /// Replace --out (and its ids file) if they exist.
    #[arg(long)]
    pub force: bool,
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

/// Objects of a folder: URDF object folders, mesh files and point-cloud files, by name.
pub fn objects_in(dir: &Path) -> Result<Vec<(String, Geometry)>> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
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
        bail!("{}: no objects (URDF folders, .obj/.ply/.stl meshes or .npy/.xyz/.ply clouds)", dir.display());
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
        bail!("--points {points}: between 16 and 1,000,000 points are sampled per object");
    }
    objects
        .par_iter()
        .enumerate()
        .map(|(i, (name, g))| {
            let s = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(i as u64);
            let cloud = match g {
                Geometry::Surface(m) => sample_surface(m, points, s).with_context(|| name.clone())?,
                Geometry::Cloud(c) => c.clone(),
            };
            if cloud.len() < 3 {
                bail!("{name}: {} points, at least 3 are needed", cloud.len());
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
                    Ok(net.encode(&input).with_context(|| name.clone())?)
                }
            }
        })
        .collect()
}

pub fn run(args: &FeaturesArgs) -> Result<()> {
    crate::fsio::check_output_file(&args.out, args.force)?;
    crate::fsio::check_output_file(&ids_sidecar(&args.out), args.force)?;
    let objects = match (&args.suite, &args.objects.objects) {
        (Some(_), Some(_)) => bail!("give either --suite faucet or --objects DIR, not both"),
        (None, None) => bail!("give --suite faucet or --objects DIR"),
        // The built-in suite, or (with metadata) exactly the objects the pipeline would run on.
        (Some(SuiteName::Faucet), None) | (None, Some(_))
            if args.suite.is_some() || args.objects.objects_meta.is_some() =>
        {
            let suite = args.objects.load()?;
            suite
                .variations
                .iter()
                .map(|v| (v.id.clone(), Geometry::Surface(object_surface(&v.object))))
                .collect()
        }
        (_, Some(dir)) => objects_in(dir)?,
        (Some(_), None) => unreachable!("the built-in suite is answered above"),
    };
    let feats = compute(&objects, args.encoder, args.weights.as_deref(), args.points, args.seed)?;
    let (n, d) = (feats.len(), feats[0].len());
    let flat: Vec<f64> = feats.iter().flat_map(|f| f.iter().map(|&v| f64::from(v))).collect();
    let ids: Vec<String> = objects.iter().map(|(id, _)| id.clone()).collect();
    write_atomic(&args.out, &npy_bytes(n, d, &flat)?)?;
    write_atomic(&ids_sidecar(&args.out), &ids_csv_bytes(&ids))?;
    outln!(
        "wrote {n} x {d} features to {} (ids in {})",
        args.out.display(),
        ids_sidecar(&args.out).display()
    )?;
    Ok(())
}
