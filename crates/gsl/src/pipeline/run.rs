//! The run directory and its first stages: opening (config, marker, lock-free checks), the
//! phase driver, the generalist and the evaluations (Table 1). The partition, specialists and
//! fine-tune stages add their methods to `Run` in their own files.

use super::config::{self, RunConfig};
use super::layout::{self, Phase, CONFIG_FILE, DONE_FILE, MARKER_FILE, SUMMARY_FILE, TABLE_CSV, TABLE_FILE};
use super::progress::Progress;
use super::records::{read_checked, specialists_mean, EvalTable, RunSummary};
use crate::fsio::{read_json, write_atomic, write_json};
use crate::training::{evaluate, train_loop, Demos, LoopExtras, Plateau};
use anyhow::{bail, Context, Result};
use gsl_env::faucet::{FaucetSuite, TurnFaucet};
use gsl_env::VecEnv;
use gsl_rl::{Agent, Ppo};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Marker {
    kind: String,
    /// FNV-1a (64-bit, hex) of `config.toml`'s bytes.
    config_hash: String,
}

/// The marker's fingerprint of `config.toml`.
fn config_hash(text: &str) -> String {
    format!("{:016x}", gsl_seed::fingerprint(text.as_bytes()))
}

/// Whether `dir` holds nothing but its lock file.
pub(crate) fn only_lock_inside(dir: &Path) -> Result<bool> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    for e in entries {
        let name = e?.file_name();
        if name != layout::LOCK_FILE && !gsl_io::is_temporary(&name) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Removes the `.gsl-*.tmp` files a kill left directly in `dir` (call under its lock).
pub(crate) fn remove_own_temporaries(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if gsl_io::is_temporary(&e.file_name()) && e.file_type().is_ok_and(|t| t.is_file()) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// An open run directory with its resolved config and the suite it runs on.
pub struct Run {
    pub dir: PathBuf,
    pub cfg: RunConfig,
    pub suite: Arc<FaucetSuite>,
    pub progress: Progress,
}

/// The phases of a run with k specialists, in order.
pub fn phases(k: usize) -> Vec<Phase> {
    let mut v = vec![Phase::Generalist, Phase::Eval, Phase::Partition];
    v.extend((0..k).map(Phase::Specialist));
    v.extend([Phase::Demos, Phase::Finetune, Phase::FinalEval]);
    v
}

impl Run {
    /// Opens `dir`: a new run is created with `requested` (or the quick preset); an existing
    /// one continues with its own config, and a different `requested` config is an error.
    pub fn open(dir: &Path, requested: Option<RunConfig>, progress: Progress) -> Result<Run> {
        let path = dir.join(CONFIG_FILE);
        let marker_path = dir.join(MARKER_FILE);
        if !path.exists() && dir.exists() && !only_lock_inside(dir)? {
            if gsl_rl::checkpoint::has_checkpoint(dir) {
                bail!("{}: a `gsl train` output (it has a checkpoint), not a run directory: pick another --run-dir", dir.display());
            }
            if marker_path.exists() || layout::phases_dir(dir).exists() {
                bail!(
                    "{}: config.toml is missing from this run directory, so it cannot be resumed safely: restore it, or start a new --run-dir",
                    dir.display()
                );
            }
            bail!(
                "{} exists and is not a gsl run directory (no config.toml): pick a new or empty --run-dir",
                dir.display()
            );
        }
        let cfg = if path.exists() {
            let text =
                std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
            let hash = config_hash(&text);
            let marked = marker_path.exists();
            if marked {
                let marker: Marker = read_json(&marker_path)?;
                if marker.config_hash != hash {
                    bail!(
                        "{} was changed after the run started (it no longer matches {}): restore it, or start a new --run-dir",
                        path.display(),
                        marker_path.display()
                    );
                }
            }
            // Parsed before anything is written: someone else's config.toml gets nothing added.
            let saved = RunConfig::parse_saved(&text)
                .with_context(|| format!("{}: not a gsl run config", path.display()))?;
            if !marked {
                // A run directory made before the marker existed: adopt it.
                write_json(&marker_path, &Marker { kind: "run".into(), config_hash: hash })?;
            }
            match requested {
                Some(r) if !r.same_run(&saved) => bail!(
                    "{} was made by another config (see {}); run without --preset/--config/--seed to resume it, or pick a new --run-dir",
                    dir.display(),
                    path.display()
                ),
                // The executor may change between invocations; the run's identity may not.
                Some(r) => RunConfig { executor: r.executor, ..saved },
                None => saved,
            }
        } else {
            let cfg = requested.unwrap_or_else(|| RunConfig::preset(config::Preset::Quick));
            cfg.validate()?;
            // A start killed while it wrote config.toml left its temporary: ours, under our lock.
            remove_own_temporaries(dir);
            // The suite before anything is written: a folder too small for k fails here.
            let suite = cfg.suite.load()?;
            cfg.check_suite(&suite)?;
            check_feature_file(&cfg, &suite)?;
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
            let text = cfg.to_toml();
            write_atomic(&path, text.as_bytes())?;
            write_json(&marker_path, &Marker { kind: "run".into(), config_hash: config_hash(&text) })?;
            return Ok(Run { dir: dir.to_owned(), cfg, suite: Arc::new(suite), progress });
        };
        let suite = cfg.suite.load()?;
        check_feature_file(&cfg, &suite)?;
        Ok(Run { dir: dir.to_owned(), cfg, suite: Arc::new(suite), progress })
    }

    pub fn phase_dir(&self, phase: Phase) -> PathBuf {
        layout::phase_dir(&self.dir, phase)
    }

    pub fn is_done(&self, phase: Phase) -> bool {
        layout::is_done(&self.dir, phase)
    }

    pub(super) fn mark_done(&self, phase: Phase) -> Result<()> {
        write_atomic(&self.phase_dir(phase).join(DONE_FILE), b"")
    }

    fn task_json(&self, phase: Phase, variations: &[usize]) -> serde_json::Value {
        serde_json::json!({"env": "faucet", "phase": phase.name(), "variations": variations})
    }

    fn venv(&self, variations: Vec<usize>, seed: u64) -> Result<VecEnv<TurnFaucet>> {
        let envs = (0..self.cfg.ppo.num_envs)
            .map(|_| TurnFaucet::new(self.suite.clone(), self.cfg.task.clone()))
            .collect();
        Ok(VecEnv::new(envs, variations, seed)?)
    }

    pub(super) fn all_variations(&self) -> Vec<usize> {
        (0..self.suite.len()).collect()
    }

    /// Runs every phase not yet done, in order, and returns the summary.
    pub fn execute(&self) -> Result<RunSummary> {
        self.execute_with(true)
    }

    /// Every phase, or only those up to the specialists (`finetune` false: an experiment arm
    /// that compares partitions by specialist success alone).
    pub fn execute_with(&self, finetune: bool) -> Result<RunSummary> {
        self.generalist()?;
        let table = self.eval()?;
        let part = self.partition(&table)?;
        let specialists = self.specialists(&part)?;
        let selected = &part.selected;
        let mut summary = RunSummary {
            generalist: table.stats,
            selected: selected.len(),
            group_sizes: part.groups.iter().map(Vec::len).collect(),
            selected_generalist: table.mean_over(selected),
            selected_specialists: specialists_mean(&specialists),
            specialist_success: specialists.iter().map(|s| s.mean_success).collect(),
            selected_final: None,
            final_all: None,
            demo_episodes: None,
        };
        if finetune {
            let demos = self.demos(&part)?;
            self.finetune(&demos)?;
            let fin = self.final_eval()?;
            summary.selected_final = Some(fin.mean_over(selected));
            summary.final_all = Some(fin.stats);
            summary.demo_episodes = Some(demos.num_episodes());
        }
        write_json(&self.dir.join(SUMMARY_FILE), &summary)?;
        Ok(summary)
    }

    /// Trains (or resumes) a PPO run in `phases/<name>/` on `variations`, starting from `init`'s
    /// weights when given.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn train_phase(
        &self,
        name: Phase,
        variations: Vec<usize>,
        steps: u64,
        init: Option<&Agent>,
        demos: Option<Demos>,
        plateau: Option<Plateau>,
        mark_done: bool,
    ) -> Result<()> {
        if self.is_done(name) {
            return Ok(());
        }
        let dir = self.phase_dir(name);
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let seed = gsl_seed::stream(self.cfg.seed, &name.name());
        let mut venv = self.venv(variations.clone(), seed)?;
        let mut ppo = if gsl_rl::checkpoint::has_checkpoint(&dir) {
            let (ppo, _, damaged) = Ppo::load_resumable(&dir)?;
            if let Some(e) = damaged {
                self.progress.warn(&format!("warning: {name}: {e}; resuming from the checkpoint before it"));
            }
            ppo.check_dims(&dir, venv.obs_dim(), venv.action_dim())?;
            ppo.check_made_by(&dir, &self.cfg.ppo, seed)?;
            self.progress
                .say(&format!("{name}: resuming at step {} (update {})", ppo.global_step, ppo.update));
            ppo
        } else {
            let mut ppo = Ppo::new(self.cfg.ppo.clone(), venv.obs_dim(), venv.action_dim(), 1.0, seed)?;
            if let Some(a) = init {
                ppo.agent = a.clone();
            }
            ppo
        };
        let bar = self.progress.bar(&name.name(), steps, ppo.global_step);
        train_loop(
            &mut ppo,
            &mut venv,
            steps,
            &dir,
            &self.task_json(name, &variations),
            LoopExtras { demos, plateau },
            |s| bar.update(s),
        )?;
        bar.finish(&format!("done at {} steps", ppo.global_step));
        if mark_done {
            self.mark_done(name)?;
        }
        Ok(())
    }

    pub(super) fn load_agent(&self, name: Phase) -> Result<Agent> {
        let (agent, _) = gsl_rl::checkpoint::load_agent(&self.phase_dir(name))
            .with_context(|| format!("phase {name} has no policy"))?;
        Ok(agent)
    }

    pub fn generalist(&self) -> Result<()> {
        let g = &self.cfg.generalist;
        let plateau = Plateau { window: g.plateau_window, margin: g.plateau_margin, test: g.plateau_test };
        self.train_phase(Phase::Generalist, self.all_variations(), g.steps, None, None, Some(plateau), true)
    }

    pub(super) fn eval_seed(&self) -> u64 {
        // One seed for every evaluation, so the tables compare on the same episodes.
        gsl_seed::stream(self.cfg.seed, "eval")
    }

    fn eval_phase(&self, name: Phase, policy: Phase, cfg: &config::EvalConfig) -> Result<EvalTable> {
        let (episodes, mode) = (cfg.episodes, cfg.mode);
        let path = self.phase_dir(name).join(TABLE_FILE);
        if self.is_done(name) {
            let n = self.suite.len();
            return read_checked(&path, |t: &EvalTable| t.check(Some(n)));
        }
        self.progress.say(&format!("{name}: {} variations x {episodes} episodes", self.suite.len()));
        let agent = self.load_agent(policy)?;
        let rows = evaluate(
            &agent,
            self.suite.clone(),
            &self.cfg.task,
            &self.all_variations(),
            episodes,
            self.eval_seed(),
            mode,
        )?;
        let table = EvalTable::new(rows, mode);
        std::fs::create_dir_all(self.phase_dir(name))?;
        write_json(&path, &table)?;
        write_atomic(&self.phase_dir(name).join(TABLE_CSV), &table_csv(&table, &self.suite))?;
        self.mark_done(name)?;
        for (m, s) in [("deterministic", &table.stats_deterministic), ("stochastic", &table.stats_stochastic)]
        {
            if let Some(s) = s {
                self.progress.say(&format!(
                    "{name} ({m}): mean {:.1}%  median {:.1}%  min {:.1}%  max {:.1}%",
                    100.0 * s.mean,
                    100.0 * s.median,
                    100.0 * s.min,
                    100.0 * s.max
                ));
            }
        }
        Ok(table)
    }

    pub fn eval(&self) -> Result<EvalTable> {
        self.eval_phase(Phase::Eval, Phase::Generalist, &self.cfg.eval)
    }

    pub fn final_eval(&self) -> Result<EvalTable> {
        self.eval_phase(Phase::FinalEval, Phase::Finetune, &self.cfg.final_eval)
    }
}

/// A run's `[partition] features` file, read and matched to the suite before the first phase
/// (not after hours of generalist): it exists, parses and has a row for every object.
fn check_feature_file(cfg: &RunConfig, suite: &FaucetSuite) -> Result<()> {
    if cfg.partition.features.as_os_str().is_empty() {
        return Ok(());
    }
    let ids: Vec<String> = suite.variations.iter().map(|v| v.id.clone()).collect();
    crate::feature_file::rows_for(&cfg.partition.features, &ids).context("[partition] features").map(|_| ())
}

/// Table 1 as CSV: a row per variation (its family empty for a folder's objects).
fn table_csv(t: &EvalTable, suite: &FaucetSuite) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct Row<'a> {
        variation: usize,
        id: &'a str,
        family: &'a str,
        episodes: u64,
        success_rate: f64,
        mean_return: f64,
        success_deterministic: Option<f64>,
        success_stochastic: Option<f64>,
    }
    let rows: Vec<Row> = t
        .rows
        .iter()
        .map(|r| Row {
            variation: r.variation,
            id: &r.id,
            family: suite.variations[r.variation].info.as_ref().map_or("", |i| i.family.name()),
            episodes: r.episodes,
            success_rate: r.success_rate,
            mean_return: r.mean_return,
            success_deterministic: r.deterministic.map(|m| m.success_rate),
            success_stochastic: r.stochastic.map(|m| m.success_rate),
        })
        .collect();
    crate::fsio::csv_bytes(&rows)
}
