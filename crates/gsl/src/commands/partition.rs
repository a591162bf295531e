//! `gsl partition`: split variations into groups for specialists by their features.

use crate::feature_file::{self, FeatureTable};
use crate::fsio::write_atomic;
use anyhow::{Context, Result};
use gsl_partition::{partition, Method, PartitionConfig, PartitionError};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct PartitionArgs {
    /// Feature matrix: .npy (f32/f64, [n, d], C order) or .csv (optional header; a first
    /// column named `id` holds the variation ids).
    #[arg(long, value_name = "FILE")]
    pub features: PathBuf,
    /// Number of groups (one specialist each).
    #[arg(short = 'k', long = "k", value_name = "K")]
    pub k: usize,
    /// random | kmeans | balanced-greedy (the paper) | balanced-optimal (exact balanced k-means).
    #[arg(long, default_value = "balanced-greedy")]
    pub method: Method,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PCA target dimension (the paper: 2).
    #[arg(long, value_name = "D", default_value_t = 2, conflicts_with = "no_pca")]
    pub pca: usize,
    /// Keep the features' own dimension.
    #[arg(long)]
    pub no_pca: bool,
    /// Skip the L2 normalisation of each row.
    #[arg(long)]
    pub no_normalize: bool,
    /// k-means restarts; the lowest inertia wins.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub n_init: usize,
    /// Write the JSON here (atomically) instead of standard output.
    #[arg(long, value_name = "FILE.json")]
    pub out: Option<PathBuf>,
    /// Replace --out if it exists.
    #[arg(long, requires = "out")]
    pub force: bool,
}

impl PartitionArgs {
    pub fn config(&self) -> PartitionConfig {
        PartitionConfig {
            method: self.method,
            k: self.k,
            seed: self.seed,
            normalize: !self.no_normalize,
            pca_dims: (!self.no_pca).then_some(self.pca),
            n_init: self.n_init,
        }
    }
}

/// The JSON `gsl partition` prints: the groups by id, with what they were computed from.
#[derive(Debug, Clone, Serialize)]
pub struct PartitionReport {
    pub method: Method,
    pub k: usize,
    pub seed: u64,
    pub n: usize,
    /// Dimension of the input features.
    pub d: usize,
    pub normalize: bool,
    pub pca_dims: Option<usize>,
    pub n_init: usize,
    pub ids: Vec<String>,
    /// Group of each row, in 0..k.
    pub labels: Vec<usize>,
    /// The ids in each group, in row order.
    pub groups: Vec<Vec<String>>,
    pub sizes: Vec<usize>,
    /// Group centroids in the reduced (normalised, PCA) space.
    pub centroids: Vec<Vec<f64>>,
    /// Sum of squared Euclidean distances of rows to their group's centroid, in that space.
    pub cost: f64,
    /// Variance fraction of each kept PCA component; null without PCA.
    pub explained_variance_ratio: Option<Vec<f64>>,
}

/// Partition a loaded feature table: the library call behind `gsl partition`.
pub fn partition_table(table: &FeatureTable, cfg: &PartitionConfig) -> Result<PartitionReport> {
    let out = partition(&table.points, cfg).map_err(|e| match e {
        // Name the variation, not just its 0-based row.
        PartitionError::ZeroNorm { row } => anyhow::anyhow!(
            "variation '{}' (row {row}) has zero L2 norm and cannot be normalised (use --no-normalize, or drop it)",
            table.ids[row]
        ),
        e => e.into(),
    })?;
    let p = out.partition;
    let groups = p.groups().iter().map(|g| g.iter().map(|&i| table.ids[i].clone()).collect()).collect();
    Ok(PartitionReport {
        method: cfg.method,
        k: cfg.k,
        seed: cfg.seed,
        n: table.points.n(),
        d: table.points.d(),
        normalize: cfg.normalize,
        pca_dims: cfg.pca_dims,
        n_init: cfg.n_init,
        ids: table.ids.clone(),
        sizes: p.sizes(),
        labels: p.labels,
        groups,
        centroids: p.centroids,
        cost: p.cost,
        explained_variance_ratio: out.explained_variance_ratio,
    })
}

pub fn run(args: &PartitionArgs) -> Result<()> {
    if let Some(out) = &args.out {
        crate::fsio::check_output_file(out, args.force)?;
    }
    let table = feature_file::load(&args.features)?;
    let report =
        partition_table(&table, &args.config()).with_context(|| args.features.display().to_string())?;
    let mut json = serde_json::to_string_pretty(&report)?;
    json.push('\n');
    match &args.out {
        Some(path) => write_atomic(path, json.as_bytes())?,
        None => out!("{json}")?,
    }
    Ok(())
}
