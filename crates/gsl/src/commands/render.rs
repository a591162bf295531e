//! `gsl render`: a policy's episodes on one variation as an animated GIF (or PNG frames).

use super::env::{RolloutPolicy, SuiteArgs, TaskArgs};
use crate::training::{eval_policy, EvalMode};
use crate::video::{record_episode, CameraChoice};
use anyhow::{bail, Result};
use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::{TaskConfig, TurnFaucet};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// A trained faucet policy: a `gsl train` output or a run's phase (RUN/phases/generalist).
    #[arg(long, value_name = "DIR", conflicts_with = "policy")]
    pub checkpoint: Option<PathBuf>,
    /// Without a checkpoint: the scripted expert or random actions.
    #[arg(long, value_enum)]
    pub policy: Option<RolloutPolicy>,
    /// The variation to watch (an id such as faucet-0003).
    #[arg(long)]
    pub variation: String,
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub episodes: u64,
    /// How a checkpoint's policy acts: its mean action or sampled actions.
    #[arg(long, value_enum, default_value = "deterministic")]
    pub mode: EvalMode,
    /// Episode seeds as `gsl eval --seed` (checkpoints) or `gsl env rollout --seed` uses them, so
    /// the episodes shown are the ones those commands count.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A .gif (all episodes one after the other), or a folder for one .gif per episode.
    #[arg(long, value_name = "FILE.gif|DIR")]
    pub out: PathBuf,
    /// Pixels per side.
    #[arg(long, default_value_t = 256)]
    pub size: usize,
    /// Keep every N-th control step as a frame (the GIF plays in real time either way).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=200))]
    pub every: u64,
    #[arg(long, value_enum, default_value = "closeup")]
    pub camera: CameraChoice,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub suite: SuiteArgs,
    #[command(flatten)]
    pub task: TaskArgs,
}

pub fn run(args: &RenderArgs) -> Result<()> {
    if !crate::video::SIZES.contains(&args.size) {
        bail!(
            "--size {}: pictures are {} to {} pixels across",
            args.size,
            crate::video::SIZES.start(),
            crate::video::SIZES.end()
        );
    }
    let to_dir = args.out.extension().is_none_or(|e| !e.eq_ignore_ascii_case("gif"));
    if to_dir {
        crate::fsio::check_output_dir(&args.out, args.force, None)?;
    } else {
        crate::fsio::check_output_file(&args.out, args.force)?;
    }
    let suite = Arc::new(match &args.checkpoint {
        Some(dir) => args.suite.load_or(super::train::checkpoint_suite_version(dir)?)?,
        None => args.suite.load(args.task.over(&TaskConfig::default())?.agent)?,
    });
    let variation = super::env::find(&suite, &args.variation)?;
    let policy = match (&args.checkpoint, args.policy) {
        (Some(dir), _) => {
            let (agent, task) = super::train::load_faucet_policy(dir, &suite)?;
            Policy::Trained(Box::new(agent), task)
        }
        (None, Some(p)) => Policy::Scripted(p, args.task.over(&TaskConfig::default())?),
        (None, None) => bail!("give --checkpoint DIR or --policy expert|random"),
    };
    let task = match &policy {
        Policy::Trained(_, t) | Policy::Scripted(_, t) => t.clone(),
    };
    let mut env = TurnFaucet::new(suite.clone(), task.clone());
    let every = args.every as usize;
    let delay_ms = (1000.0 * every as f32 / task.control_hz) as u32;
    let mut all = Vec::new();
    if to_dir {
        std::fs::create_dir_all(&args.out)?;
    }
    for e in 0..args.episodes {
        let (frames, success) = match &policy {
            Policy::Trained(agent, _) => {
                // The seeds `gsl eval` uses: this is the episode it counted.
                let seed = gsl_seed::eval_episode(args.seed, variation, e);
                let mut act = eval_policy(agent, args.mode, seed);
                record_episode(&mut env, seed, variation, args.camera, args.size, every, |_, obs| act(obs))?
            }
            Policy::Scripted(p, _) => {
                let seed = gsl_seed::rollout_episode(args.seed, e);
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.seed);
                let mut expert = Expert::default();
                let p = *p;
                record_episode(&mut env, seed, variation, args.camera, args.size, every, |env, _| match p {
                    RolloutPolicy::Expert => expert.act(env),
                    RolloutPolicy::Random => {
                        (0..task.action_dim()).map(|_| rng.random_range(-1.0f32..1.0)).collect()
                    }
                })?
            }
        };
        outln!("episode {e}: {} frames, {}", frames.len(), if success { "success" } else { "no success" })?;
        if to_dir {
            let gif = args.out.join(format!("episode-{e}.gif"));
            // --force replaces a GIF, never a link, folder or FIFO put where one goes.
            crate::fsio::check_output_file(&gif, args.force)?;
            crate::video::write(&gif, &frames, delay_ms)?;
        } else {
            all.extend(frames);
        }
    }
    if !to_dir {
        crate::video::write(&args.out, &all, delay_ms)?;
    }
    outln!("wrote {}", args.out.display())?;
    Ok(())
}

enum Policy {
    Trained(Box<gsl_rl::Agent>, TaskConfig),
    Scripted(RolloutPolicy, TaskConfig),
}
