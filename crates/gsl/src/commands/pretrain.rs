//! `gsl pretrain-encoder`: PointNet++ trained on the procedural shape corpus.

use anyhow::{Context, Result};
use gsl_pointcloud::pretrain::{accuracy, holdout_seed, save, train, PretrainConfig};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct PretrainArgs {
    /// Weights file to write (safetensors, yanx27 names; config and accuracy in its metadata).
    #[arg(long, value_name = "FILE.safetensors")]
    pub out: PathBuf,
    #[arg(long)]
    pub steps: Option<usize>,
    #[arg(long)]
    pub batch: Option<usize>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &PretrainArgs) -> Result<()> {
    // Checked before hours of training, not after.
    crate::fsio::check_output_file(&args.out, args.force)?;
    let mut cfg = PretrainConfig { seed: args.seed, ..PretrainConfig::default() };
    if let Some(s) = args.steps {
        cfg.steps = s;
    }
    if let Some(b) = args.batch {
        cfg.batch = b;
    }
    let t = Instant::now();
    let holdout = cfg.holdout;
    let net = train(cfg.clone(), |step, loss, acc| {
        eprintln!(
            "step {step:>5}  loss {loss:.3}  train accuracy {:.1}%  {:.0} s",
            100.0 * acc,
            t.elapsed().as_secs_f64()
        );
    });
    let acc = accuracy(&net, holdout_seed(cfg.seed), 0, holdout);
    save(&net, &args.out, acc).with_context(|| format!("cannot write {}", args.out.display()))?;
    outln!(
        "held-out accuracy {:.1}% on {holdout} shapes; wrote {} in {:.0} s",
        100.0 * acc,
        args.out.display(),
        t.elapsed().as_secs_f64()
    )?;
    Ok(())
}
