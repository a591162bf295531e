//! `gsl features`: one feature vector per object, from its point cloud, for `gsl partition`.

use super::env::SuiteArgs;
use crate::feature_file::{ids_csv_bytes, ids_sidecar, npy_bytes};
use crate::features::{compute, objects_in, suite_objects, Encoder};
use crate::fsio::write_atomic;
use anyhow::{bail, Result};
use std::path::PathBuf;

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
            // The Panda's suite: the pipeline's default agent.
            suite_objects(&args.objects.load(gsl_env::faucet::task::AgentKind::Panda)?)
        }
        (_, Some(dir)) => objects_in(dir)?,
        (Some(_), None) => unreachable!("the built-in suite is answered above"),
    };
    let feats = compute(&objects, args.encoder, args.weights.as_deref(), args.points, args.seed)?;
    let (n, d) = (feats.len(), feats[0].len());
    let flat: Vec<f64> = feats.iter().flat_map(|f| f.iter().map(|&v| f64::from(v))).collect();
    let ids: Vec<String> = objects.iter().map(|(id, _)| id.clone()).collect();
    // Checked again now: a link or FIFO put at --out while the features were computed (minutes
    // for a large suite) is refused, not replaced.
    crate::fsio::check_output_file(&args.out, args.force)?;
    crate::fsio::check_output_file(&ids_sidecar(&args.out), args.force)?;
    write_atomic(&args.out, &npy_bytes(n, d, &flat)?)?;
    write_atomic(&ids_sidecar(&args.out), &ids_csv_bytes(&ids))?;
    outln!(
        "wrote {n} x {d} features to {} (ids in {})",
        args.out.display(),
        ids_sidecar(&args.out).display()
    )?;
    Ok(())
}
