//! `gsl train` and `gsl eval`: PPO on Pendulum or the faucet suite, with checkpoints,
//! metrics.csv and exact resume; per-variation evaluation of a checkpoint.

use super::env::SuiteArgs;
use crate::fsio::write_atomic;
use crate::pipeline::config::{legacy_mass_matrix_per_step, legacy_task_agent, load_settings, Settings};
use crate::pipeline::layout::{self, CONFIG_FILE};
use crate::training::{evaluate, train_loop, LoopExtras};
use anyhow::{bail, Context, Result};
use gsl_env::faucet::SuiteVersion;
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::pendulum::Pendulum;
use gsl_env::{Env, VecEnv};
use gsl_rl::{Ppo, PpoConfig, UpdateStats};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvName {
    Pendulum,
    Faucet,
}

/// The TOML a run is configured by: PPO's hyper-parameters and the faucet task's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub ppo: PpoConfig,
    pub task: TaskConfig,
}

impl TrainConfig {
    /// Defaults that suit each environment: the paper's for the faucet; for Pendulum the same
    /// hyper-parameters with 4 environments (what the SB3 comparison runs).
    pub fn for_env(env: EnvName) -> TrainConfig {
        let mut c = TrainConfig::default();
        if env == EnvName::Pendulum {
            c.ppo.num_envs = 4;
        }
        c
    }

    /// Reads a TOML file (if any) over the env's defaults, the task flags over both; unknown
    /// keys are errors naming the key.
    pub fn load(path: Option<&Path>, env: EnvName, task: &super::env::TaskArgs) -> Result<TrainConfig> {
        load_settings(&TrainConfig::for_env(env), path, task.overlay()?)
    }

    /// A training folder's `config.toml` (one without `[task] agent` means the fingertip task).
    pub fn parse_saved(text: &str) -> Result<TrainConfig> {
        crate::pipeline::config::parse_saved(&TrainConfig::for_env(EnvName::Faucet), text)
    }
}

impl Settings for TrainConfig {
    fn validate(&self) -> Result<()> {
        self.ppo.validate().map_err(|e| anyhow::anyhow!("[ppo] {e}"))?;
        self.task.validate().map_err(|e| anyhow::anyhow!("[task] {e}"))?;
        Ok(())
    }

    fn legacy(saved: &mut toml::Table) {
        legacy_task_agent(saved);
        legacy_mass_matrix_per_step(saved);
    }
}

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    #[arg(long, value_enum)]
    pub env: EnvName,
    #[command(flatten)]
    pub suite: SuiteArgs,
    #[command(flatten)]
    pub task: super::env::TaskArgs,
    /// Comma-separated variation indices to train on (default: all).
    #[arg(long, value_delimiter = ',')]
    pub variations: Option<Vec<usize>>,
    /// Environment steps in total (default: 200,000 for Pendulum, 3,000,000 for the faucet).
    #[arg(long)]
    pub steps: Option<u64>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// TOML with [ppo] and [task] tables over the defaults.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Run directory: checkpoint, metrics.csv, config.toml.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Continue from DIR's last checkpoint.
    #[arg(long)]
    pub resume: bool,
    #[arg(long)]
    pub json: bool,
    /// No per-update lines.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Serialize)]
pub struct TrainSummary {
    pub steps: u64,
    pub updates: u64,
    pub mean_return: Option<f64>,
    pub success_rate: Option<f64>,
}

fn faucet_venv(
    suite: Arc<FaucetSuite>,
    task: &TaskConfig,
    n: usize,
    variations: Vec<usize>,
    seed: u64,
) -> Result<VecEnv<TurnFaucet>> {
    let envs = (0..n).map(|_| TurnFaucet::new(suite.clone(), task.clone())).collect();
    Ok(VecEnv::new(envs, variations, seed)?)
}

pub fn run_train(args: &TrainArgs) -> Result<()> {
    let mut cfg = TrainConfig::load(args.config.as_deref(), args.env, &args.task)?;
    let total = args.steps.unwrap_or(if args.env == EnvName::Pendulum { 200_000 } else { 3_000_000 });
    let dir = &args.out;
    let config_path = dir.join(CONFIG_FILE);
    if args.resume {
        let saved = std::fs::read_to_string(&config_path)
            .with_context(|| format!("--resume: no run in {}", dir.display()))?;
        let saved = TrainConfig::parse_saved(&saved)
            .with_context(|| format!("{}: unreadable", config_path.display()))?;
        if (args.config.is_some() || args.task.any()) && saved != cfg {
            bail!("{} was made by another config; resume without --config or use a new --out", dir.display());
        }
        cfg = saved;
    } else if dir.join(crate::pipeline::layout::MARKER_FILE).exists()
        || crate::pipeline::layout::phases_dir(dir).exists()
    {
        bail!(
            "{} is a `gsl run` or `gsl experiment` directory, not a `gsl train` output: choose another --out",
            dir.display()
        );
    } else if gsl_rl::checkpoint::has_checkpoint(dir) {
        bail!("{} already holds a run; pass --resume to continue it or choose another --out", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write_atomic(&config_path, crate::pipeline::config::toml_text(&cfg).as_bytes())?;
    let task_json = serde_json::json!({"env": args.env, "variations": args.variations, "objects": args.suite.objects, "suite_size": args.suite.suite_size, "suite_seed": args.suite.suite_seed, "suite_version": args.suite.suite_version.unwrap_or(cfg.task.agent.default_suite())});
    let quiet = args.quiet || args.json;
    let log = |s: &UpdateStats| {
        if !quiet {
            let sr = s.success_rate.map_or(String::new(), |r| format!(" success {:.1}%", 100.0 * r));
            eprintln!(
                "update {:>4}  steps {:>8}  return {:>9}{sr}  kl {:.4}  epochs {:>2}  {:.0} samples/s",
                s.update,
                s.steps,
                s.mean_return.map_or("-".into(), |r| format!("{r:.2}")),
                s.approx_kl,
                s.epochs_run,
                s.samples_per_second
            );
        }
    };
    let stats = match args.env {
        EnvName::Pendulum => {
            let mut venv =
                VecEnv::new((0..cfg.ppo.num_envs).map(|_| Pendulum::new()).collect(), vec![0], args.seed)?;
            let mut ppo = start(args, &cfg, 3, 1, 2.0)?;
            train_loop(&mut ppo, &mut venv, total, dir, &task_json, LoopExtras::default(), log)?
        }
        EnvName::Faucet => {
            let suite = Arc::new(args.suite.load(cfg.task.agent)?);
            let variations = select(&suite, &args.variations)?;
            let mut venv = faucet_venv(suite, &cfg.task, cfg.ppo.num_envs, variations, args.seed)?;
            let mut ppo = start(args, &cfg, venv.obs_dim(), venv.action_dim(), 1.0)?;
            train_loop(&mut ppo, &mut venv, total, dir, &task_json, LoopExtras::default(), log)?
        }
    };
    let (ppo, _) = Ppo::load(dir)?;
    // The last update's numbers (or the checkpoint's, if nothing was left to do).
    let last = stats.last();
    let summary = TrainSummary {
        steps: ppo.global_step,
        updates: ppo.update,
        mean_return: last.and_then(|s| s.mean_return),
        success_rate: if args.env == EnvName::Faucet { last.and_then(|s| s.success_rate) } else { None },
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        let sr = summary.success_rate.map_or(String::new(), |r| format!(", success rate {:.1}%", 100.0 * r));
        outln!(
            "trained {} steps ({} updates): mean return {}{sr}",
            summary.steps,
            summary.updates,
            summary.mean_return.map_or("-".into(), |r| format!("{r:.2}"))
        )?;
    }
    Ok(())
}

fn start(args: &TrainArgs, cfg: &TrainConfig, obs: usize, act: usize, bound: f32) -> Result<Ppo> {
    if args.resume {
        let (ppo, _, damaged) = Ppo::load_resumable(&args.out)?;
        if let Some(e) = damaged {
            eprintln!("warning: {e}; resuming from the checkpoint before it");
        }
        ppo.check_dims(&args.out, obs, act)?;
        ppo.check_made_by(&args.out, &cfg.ppo, args.seed)?;
        Ok(ppo)
    } else {
        Ok(Ppo::new(cfg.ppo.clone(), obs, act, bound, args.seed)?)
    }
}

fn select(suite: &FaucetSuite, variations: &Option<Vec<usize>>) -> Result<Vec<usize>> {
    match variations {
        None => Ok((0..suite.len()).collect()),
        Some(v) => {
            if let Some(&bad) = v.iter().find(|&&i| i >= suite.len()) {
                bail!(
                    "--variations: {bad} does not exist (the suite has {} variations, 0..{})",
                    suite.len(),
                    suite.len() - 1
                );
            }
            if v.is_empty() {
                bail!("--variations: empty list");
            }
            Ok(v.clone())
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A run directory written by `gsl train` (or a pipeline phase).
    #[arg(long, value_name = "DIR")]
    pub checkpoint: PathBuf,
    #[command(flatten)]
    pub suite: SuiteArgs,
    #[arg(long, value_delimiter = ',')]
    pub variations: Option<Vec<usize>>,
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The mode of the `success` column (both are always run and printed).
    #[arg(long, value_enum, default_value = "deterministic")]
    pub mode: crate::training::EvalMode,
    #[arg(long)]
    pub json: bool,
}

/// A faucet policy and the task it was trained on: a `gsl train` output (its `config.toml`) or a
/// pipeline phase directory (`RUN/phases/NAME`, its run's config); checked against the suite's
/// observation and action sizes.
pub fn load_faucet_policy(
    checkpoint: &Path,
    suite: &Arc<FaucetSuite>,
) -> Result<(gsl_rl::Agent, TaskConfig)> {
    let (agent, sidecar) = gsl_rl::checkpoint::load_agent(checkpoint)?;
    if sidecar.task.get("env").and_then(|e| e.as_str()) == Some("pendulum") {
        bail!("{}: a Pendulum policy, not a faucet policy", checkpoint.display());
    }
    let config_path = checkpoint.join(CONFIG_FILE);
    let run_config = layout::run_dir_of_phase(checkpoint).join(CONFIG_FILE);
    let cfg = match (std::fs::read_to_string(&config_path), std::fs::read_to_string(&run_config)) {
        (Ok(t), _) => {
            TrainConfig::parse_saved(&t).with_context(|| format!("{}: unreadable", config_path.display()))?
        }
        (Err(_), Ok(t)) => {
            let run = crate::pipeline::config::RunConfig::parse_saved(&t)
                .with_context(|| format!("{}: unreadable", run_config.display()))?;
            TrainConfig { ppo: run.ppo, task: run.task }
        }
        _ => TrainConfig::default(),
    };
    let probe = TurnFaucet::new(suite.clone(), cfg.task.clone());
    if (agent.obs_dim(), agent.act_dim()) != (probe.obs_dim(), probe.action_dim()) {
        bail!(
            "{}: policy for observations {} / actions {}, but the faucet task has {} / {}",
            checkpoint.display(),
            agent.obs_dim(),
            agent.act_dim(),
            probe.obs_dim(),
            probe.action_dim()
        );
    }
    Ok((agent, cfg.task))
}

/// The suite version a checkpoint was trained on: its run directory's `[suite] version`, or
/// what `gsl train` recorded (a record without one was made on version 1).
pub fn checkpoint_suite_version(checkpoint: &Path) -> Result<SuiteVersion> {
    let run_config = layout::run_dir_of_phase(checkpoint).join(CONFIG_FILE);
    if !checkpoint.join(CONFIG_FILE).exists() {
        if let Ok(t) = std::fs::read_to_string(&run_config) {
            let run = crate::pipeline::config::RunConfig::parse_saved(&t)
                .with_context(|| format!("{}: unreadable", run_config.display()))?;
            return Ok(run.suite.version);
        }
    }
    let (_, sidecar) = gsl_rl::checkpoint::load_agent(checkpoint)?;
    match sidecar.task.get("suite_version") {
        None => Ok(SuiteVersion::V1),
        Some(v) => serde_json::from_value(v.clone())
            .with_context(|| format!("{}: suite_version {v} is not a suite version", checkpoint.display())),
    }
}

pub fn run_eval(args: &EvalArgs) -> Result<()> {
    let suite = Arc::new(args.suite.load_or(checkpoint_suite_version(&args.checkpoint)?)?);
    let (agent, task) = load_faucet_policy(&args.checkpoint, &suite)?;
    let variations = select(&suite, &args.variations)?;
    let table = evaluate(&agent, suite, &task, &variations, args.episodes, args.seed, args.mode)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&table)?)?;
    } else {
        outln!(
            "{:<14} {:>9} {:>10} {:>14} {:>11}",
            "id",
            "success",
            "return",
            "deterministic",
            "stochastic"
        )?;
        let pct = |m: Option<crate::training::ModeEval>| {
            m.map_or("-".into(), |m| crate::percent::percent(m.success_rate))
        };
        for r in &table {
            outln!(
                "{:<14} {:>8.1}% {:>10.3} {:>14} {:>11}",
                r.id,
                100.0 * r.success_rate,
                r.mean_return,
                pct(r.deterministic),
                pct(r.stochastic)
            )?;
        }
        let n = table.len() as f64;
        let mean = |f: fn(&crate::training::VariationEval) -> f64| table.iter().map(f).sum::<f64>() / n;
        outln!(
            "mean success over {} variations: deterministic {:.1}%, stochastic {:.1}%",
            table.len(),
            100.0 * mean(|r| r.deterministic.map_or(0.0, |m| m.success_rate)),
            100.0 * mean(|r| r.stochastic.map_or(0.0, |m| m.success_rate))
        )?;
    }
    Ok(())
}
