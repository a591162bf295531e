//! The GSL-PCD pipeline (the paper's sections 3–6) over a run directory:
//!
//! 1. `generalist`: PPO on all variations (budget or plateau);
//! 2. `eval`: per-variation success of the generalist, the paper's Table 1 statistics;
//! 3. `partition`: the variations below the median, point-cloud features, PCA, k groups;
//! 4. `specialist-K`: one PPO run per group from the generalist's weights, in parallel;
//! 5. `demos`: successful episodes of each variation's specialist (or of the generalist);
//! 6. `finetune`: PPO+DAPG on all variations from the generalist's weights;
//! 7. `final-eval`: per-variation success of the fine-tuned policy.
//!
//! Every phase writes into `phases/<name>/` and ends with a `DONE` marker; a phase without one
//! is (re)started, and a training phase resumes at its last checkpoint. Every file is written
//! to a temporary name and renamed, so a kill at any moment loses at most one update.

pub mod config;
pub mod experiment;
pub mod layout;
pub mod lock;
pub mod progress;
pub mod records;
pub mod slurm;
pub mod stats;

use crate::feature_file::{ids_csv_bytes, ids_sidecar, npy_bytes};
use crate::features::{compute as compute_features, object_surface, Geometry};
use crate::fsio::{read_json, write_atomic, write_json};
use crate::training::{evaluate, train_loop, Demos, LoopExtras, Plateau, VariationEval};
use anyhow::{bail, Context, Result};
use config::{GroupsFrom, RunConfig, Selection};
use gsl_env::faucet::{FaucetSuite, TurnFaucet};
use gsl_env::VecEnv;
use gsl_partition::{PartitionConfig, Points};
use gsl_rl::dapg::{collect_successes, DemoSet};
use gsl_rl::{Agent, Ppo};
use progress::Progress;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use layout::{
    Phase, CONFIG_FILE, DEMOS_FILE, DEMOS_JSON, DONE_FILE, MARKER_FILE, PARTITION_FILE, RESULT_FILE,
    SUMMARY_FILE, TABLE_CSV, TABLE_FILE,
};
pub(crate) use records::read_checked;
pub use records::{
    specialists_mean, DemoProvenance, DemoRecord, EvalTable, PartitionRecord, RunSummary, SpecialistRecord,
    SuccessStats,
};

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

    fn mark_done(&self, phase: Phase) -> Result<()> {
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

    fn all_variations(&self) -> Vec<usize> {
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
    fn train_phase(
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

    fn load_agent(&self, name: Phase) -> Result<Agent> {
        let (agent, _) = gsl_rl::checkpoint::load_agent(&self.phase_dir(name))
            .with_context(|| format!("phase {name} has no policy"))?;
        Ok(agent)
    }

    pub fn generalist(&self) -> Result<()> {
        let g = &self.cfg.generalist;
        let plateau = Plateau { window: g.plateau_window, margin: g.plateau_margin, test: g.plateau_test };
        self.train_phase(Phase::Generalist, self.all_variations(), g.steps, None, None, Some(plateau), true)
    }

    fn eval_seed(&self) -> u64 {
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
        write_atomic(&self.phase_dir(name).join(TABLE_CSV), table_csv(&table, &self.suite).as_bytes())?;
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

    /// The variations a specialist is trained for.
    pub fn select(&self, table: &EvalTable) -> Vec<usize> {
        match self.cfg.partition.selection {
            Selection::All => table.rows.iter().map(|r| r.variation).collect(),
            Selection::BelowMedian => table
                .rows
                .iter()
                .filter(|r| r.success_rate < table.stats.median)
                .map(|r| r.variation)
                .collect(),
            Selection::LowerHalf => lower_half(&table.rows, self.cfg.eval.mode),
        }
    }

    pub fn partition(&self, table: &EvalTable) -> Result<PartitionRecord> {
        let name = Phase::Partition;
        let dir = self.phase_dir(name);
        if self.is_done(name) {
            let (n, k) = (self.suite.len(), self.cfg.partition.k);
            return read_checked(&dir.join(PARTITION_FILE), |p: &PartitionRecord| p.check(Some(n), k));
        }
        let p = &self.cfg.partition;
        let selected = self.select(table);
        if selected.len() < p.k {
            bail!(
                "{} variations are below the generalist's median success ({:.1}%), fewer than k = {} specialists; lower [partition] k or use selection = \"all\"",
                selected.len(),
                100.0 * table.stats.median,
                p.k
            );
        }
        self.progress.say(&format!(
            "partition: {} variations {}, {} features, {} into {}",
            selected.len(),
            match p.selection {
                Selection::BelowMedian => "below the median",
                Selection::LowerHalf => "in the lower half",
                Selection::All => "(all)",
            },
            p.encoder.display_name(),
            p.method,
            p.k
        ));
        let ids: Vec<String> = selected.iter().map(|&v| self.suite.variations[v].id.clone()).collect();
        if p.groups == GroupsFrom::Families {
            return self.family_partition(table, selected, ids);
        }
        let (feats, source) = if p.features.as_os_str().is_empty() {
            (self.encode(&selected)?, format!("{:?}", p.encoder).to_lowercase())
        } else {
            (features_from_file(&p.features, &ids)?, p.features.display().to_string())
        };
        let (n, d) = (feats.len(), feats[0].len());
        let flat: Vec<f64> = feats.concat();
        std::fs::create_dir_all(&dir)?;
        let npy = dir.join(layout::FEATURES_NPY);
        write_atomic(&npy, &npy_bytes(n, d, &flat)?)?;
        write_atomic(&ids_sidecar(&npy), &ids_csv_bytes(&ids))?;
        let points = Points::new(n, d, flat).context("features")?;
        if p.pca_dims > d.min(n) {
            // PCA cannot keep more components than there are features or rows.
            self.progress.say(&format!(
                "partition: pca_dims = {} is more than the {n} x {d} features allow; keeping {}",
                p.pca_dims,
                d.min(n)
            ));
        }
        let pcfg = PartitionConfig {
            method: p.method,
            k: p.k,
            seed: gsl_seed::stream(self.cfg.seed, "partition"),
            normalize: p.normalize,
            pca_dims: (p.pca_dims > 0).then_some(p.pca_dims.min(d).min(n)),
            n_init: p.n_init,
        };
        let out = gsl_partition::partition(&points, &pcfg).context("partition")?;
        let labels = out.partition.labels.clone();
        let groups = (0..p.k)
            .map(|g| selected.iter().zip(&labels).filter(|(_, &l)| l == g).map(|(&v, _)| v).collect())
            .collect();
        let record = PartitionRecord {
            features: source,
            median: table.stats.median,
            selected_ids: ids,
            selected,
            method: p.method.to_string(),
            k: p.k,
            labels,
            groups,
            cost: out.partition.cost,
            reduced: (0..out.reduced.n()).map(|i| out.reduced.row(i).to_vec()).collect(),
            explained_variance_ratio: out.explained_variance_ratio,
        };
        write_json(&dir.join(PARTITION_FILE), &record)?;
        self.mark_done(name)?;
        Ok(record)
    }

    /// The oracle: the selected variations' generator families, merged or split to k groups.
    fn family_partition(
        &self,
        table: &EvalTable,
        selected: Vec<usize>,
        ids: Vec<String>,
    ) -> Result<PartitionRecord> {
        let k = self.cfg.partition.k;
        let classes: Vec<usize> = selected
            .iter()
            .map(|&v| {
                let var = &self.suite.variations[v];
                var.info.as_ref().map(|i| i.family as usize).with_context(|| {
                    format!(
                        "[partition] groups = \"families\" needs the generator's family labels: {} has none (objects loaded from a folder carry no family)",
                        var.id
                    )
                })
            })
            .collect::<Result<_>>()?;
        let labels = gsl_partition::classes::regroup(&classes, k).context("partition")?;
        let groups = (0..k)
            .map(|g| selected.iter().zip(&labels).filter(|(_, &l)| l == g).map(|(&v, _)| v).collect())
            .collect();
        let record = PartitionRecord {
            features: format!("families ({})", gsl_partition::classes::REGROUP_RULE),
            median: table.stats.median,
            selected_ids: ids,
            selected,
            method: "oracle".into(),
            k,
            labels,
            groups,
            cost: 0.0,
            reduced: Vec::new(),
            explained_variance_ratio: None,
        };
        std::fs::create_dir_all(self.phase_dir(Phase::Partition))?;
        write_json(&self.phase_dir(Phase::Partition).join(PARTITION_FILE), &record)?;
        self.mark_done(Phase::Partition)?;
        Ok(record)
    }

    /// Encoder features of some variations' surface point clouds.
    fn encode(&self, variations: &[usize]) -> Result<Vec<Vec<f64>>> {
        let p = &self.cfg.partition;
        let objects: Vec<(String, Geometry)> = variations
            .iter()
            .map(|&v| {
                let var = &self.suite.variations[v];
                (var.id.clone(), Geometry::Surface(object_surface(&var.object)))
            })
            .collect();
        let feats = compute_features(
            &objects,
            p.encoder,
            None,
            p.points,
            gsl_seed::stream(self.cfg.seed, "features"),
        )?;
        Ok(feats.into_iter().map(|f| f.into_iter().map(f64::from).collect()).collect())
    }

    /// Trains every specialist not yet done (on this machine, `executor.jobs` at a time, or as
    /// a Slurm job array) and evaluates each on its own group.
    pub fn specialists(&self, part: &PartitionRecord) -> Result<Vec<SpecialistRecord>> {
        if self.cfg.executor.kind == config::ExecutorKind::Slurm {
            let indices: Vec<usize> = (0..part.groups.len()).collect();
            let array = slurm::SpecialistArray {
                run_dir: &self.dir,
                cfg: &self.cfg.executor.slurm,
                steps: self.cfg.specialist.steps,
                progress: &self.progress,
            };
            slurm::run_specialists(&array, &indices)?;
            return indices
                .iter()
                .map(|&i| read_json(&self.phase_dir(Phase::Specialist(i)).join(RESULT_FILE)))
                .collect();
        }
        let gen = self.load_agent(Phase::Generalist)?;
        let jobs = match self.cfg.executor.jobs {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            j => j,
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
        pool.install(|| {
            part.groups
                .par_iter()
                .enumerate()
                .map(|(i, group)| self.specialist(i, group.clone(), &gen))
                .collect::<Result<Vec<_>>>()
        })
    }

    /// One specialist, as a Slurm array task runs it (`gsl specialist`): needs the generalist
    /// and the partition done, writes only `phases/specialist-<index>/`.
    pub fn specialist_task(&self, index: usize) -> Result<SpecialistRecord> {
        if !self.is_done(Phase::Partition) {
            bail!("{}: the partition phase is not done; specialists come after it", self.dir.display());
        }
        let (n, k) = (self.suite.len(), self.cfg.partition.k);
        let part: PartitionRecord =
            read_checked(&self.phase_dir(Phase::Partition).join(PARTITION_FILE), |p: &PartitionRecord| {
                p.check(Some(n), k)
            })?;
        let group = part.groups.get(index).cloned().with_context(|| {
            format!("specialist {index} does not exist (the partition has {} groups)", part.groups.len())
        })?;
        self.specialist(index, group, &self.load_agent(Phase::Generalist)?)
    }

    /// One specialist under its phase's lock, whoever trains it (the local executor's thread or
    /// a `gsl specialist` task): a second trainer of the same specialist fails at once instead
    /// of writing over the first.
    fn specialist(&self, index: usize, group: Vec<usize>, gen: &Agent) -> Result<SpecialistRecord> {
        let phase = self.phase_dir(Phase::Specialist(index));
        std::fs::create_dir_all(&phase).with_context(|| format!("cannot create {}", phase.display()))?;
        let _lock = lock::DirLock::acquire(&phase, "a specialist")?;
        let steps = self.cfg.specialist.steps;
        self.train_and_evaluate(Phase::Specialist(index), index, group.clone(), group, steps, gen)
    }

    /// The control for specialists being more samples: no partition, the generalist trains on
    /// (fresh Adam, as a specialist) for `steps` on `train_on` — the selected variations or all
    /// of them — in `phases/continued/`, then is evaluated on the selected ones.
    pub fn continued(
        &self,
        train_on: Vec<usize>,
        selected: Vec<usize>,
        steps: u64,
    ) -> Result<SpecialistRecord> {
        let gen = self.load_agent(Phase::Generalist)?;
        self.train_and_evaluate(Phase::Continued, 0, train_on, selected, steps, &gen)
    }

    /// Trains phase `name` from `gen` on `train_on`, evaluates it on `eval_on` (both modes)
    /// and writes its `result.json`.
    fn train_and_evaluate(
        &self,
        name: Phase,
        index: usize,
        train_on: Vec<usize>,
        eval_on: Vec<usize>,
        steps: u64,
        gen: &Agent,
    ) -> Result<SpecialistRecord> {
        let result_path = self.phase_dir(name).join(RESULT_FILE);
        if self.is_done(name) {
            return read_json(&result_path);
        }
        // DONE only after the evaluation: a phase killed while evaluating resumes from its
        // finished checkpoint (the loop has nothing left to do) and evaluates again.
        self.train_phase(name, train_on, steps, Some(gen), None, None, false)?;
        let agent = self.load_agent(name)?;
        let eval = evaluate(
            &agent,
            self.suite.clone(),
            &self.cfg.task,
            &eval_on,
            self.cfg.eval.episodes,
            self.eval_seed(),
            self.cfg.eval.mode,
        )?;
        let mean_success = eval.iter().map(|r| r.success_rate).sum::<f64>() / eval.len().max(1) as f64;
        let record = SpecialistRecord { index, variations: eval_on, steps, eval, mean_success };
        write_json(&result_path, &record)?;
        self.mark_done(name)?;
        Ok(record)
    }

    /// The continued-generalist run: generalist, evaluation, the selection, the continued
    /// training for `steps` on the selected variations (`all` false) or on all, then (with
    /// `finetune`) phase 2 with demos from the continued policy where it trained.
    pub fn execute_continued(&self, all: bool, steps: u64, finetune: bool) -> Result<RunSummary> {
        self.generalist()?;
        let table = self.eval()?;
        let selected = self.select(&table);
        if selected.is_empty() {
            bail!(
                "no variation is below the generalist's median success ({:.1}%): nothing to select",
                100.0 * table.stats.median
            );
        }
        let train_on = if all { self.all_variations() } else { selected.clone() };
        let rec = self.continued(train_on.clone(), selected.clone(), steps)?;
        let mut summary = RunSummary {
            generalist: table.stats,
            selected: selected.len(),
            group_sizes: vec![selected.len()],
            selected_generalist: table.mean_over(&selected),
            selected_specialists: rec.mean_success,
            specialist_success: vec![rec.mean_success],
            selected_final: None,
            final_all: None,
            demo_episodes: None,
        };
        if finetune {
            let mut sources = vec![Phase::Generalist; self.suite.len()];
            for &v in &train_on {
                sources[v] = Phase::Continued;
            }
            let demos = self.demos_from(sources)?;
            self.finetune(&demos)?;
            let fin = self.final_eval()?;
            summary.selected_final = Some(fin.mean_over(&selected));
            summary.final_all = Some(fin.stats);
            summary.demo_episodes = Some(demos.num_episodes());
        }
        write_json(&self.dir.join(SUMMARY_FILE), &summary)?;
        Ok(summary)
    }

    /// Demos of every variation from its specialist, or from the generalist where none.
    pub fn demos(&self, part: &PartitionRecord) -> Result<DemoSet> {
        let mut sources = vec![Phase::Generalist; self.suite.len()];
        for (i, g) in part.groups.iter().enumerate() {
            for &v in g {
                sources[v] = Phase::Specialist(i);
            }
        }
        self.demos_from(sources)
    }

    /// Demos of variation v from the policy of phase `sources[v]`.
    fn demos_from(&self, sources: Vec<Phase>) -> Result<DemoSet> {
        let name = Phase::Demos;
        let dir = self.phase_dir(name);
        if self.is_done(name) {
            return Ok(DemoSet::load(&dir.join(DEMOS_FILE))?);
        }
        let mut agents = std::collections::BTreeMap::new();
        for s in &sources {
            if !agents.contains_key(s) {
                agents.insert(*s, self.load_agent(*s)?);
            }
        }
        let d = &self.cfg.demos;
        let seed = gsl_seed::stream(self.cfg.seed, "demos");
        self.progress.say(&format!("demos: up to {} successful episodes per variation", d.per_variation));
        let sets: Vec<DemoSet> = (0..self.suite.len())
            .into_par_iter()
            .map(|v| {
                let agent = &agents[&sources[v]];
                let mut env = TurnFaucet::new(self.suite.clone(), self.cfg.task.clone());
                let vseed = gsl_seed::derive(seed, "demo-variation", v as u64);
                collect_successes(&mut env, v, d.per_variation, d.max_episodes, vseed, |_, obs, _| {
                    agent.act_deterministic(obs)
                })
            })
            .collect::<Result<_, _>>()?;
        let probe = TurnFaucet::new(self.suite.clone(), self.cfg.task.clone());
        let mut all = DemoSet {
            obs_dim: gsl_env::Env::obs_dim(&probe),
            act_dim: gsl_env::Env::action_dim(&probe),
            ..Default::default()
        };
        let mut records = Vec::new();
        for (v, s) in sets.iter().enumerate() {
            all.extend(s);
            records.push(DemoRecord {
                variation: v,
                id: self.suite.variations[v].id.clone(),
                source: sources[v].name(),
                episodes: s.num_episodes(),
                samples: s.len(),
                mode: Some(crate::training::EvalMode::Deterministic),
            });
        }
        if all.is_empty() {
            bail!(
                "demos: no policy succeeded on any variation in {} episodes each; nothing to fine-tune from (train longer or raise [demos] max_episodes)",
                d.max_episodes
            );
        }
        std::fs::create_dir_all(&dir)?;
        all.save(&dir.join(DEMOS_FILE))?;
        write_json(&dir.join(DEMOS_JSON), &DemoProvenance { variations: records })?;
        self.mark_done(name)?;
        Ok(all)
    }

    pub fn finetune(&self, demos: &DemoSet) -> Result<()> {
        let gen = self.load_agent(Phase::Generalist)?;
        let f = &self.cfg.finetune;
        let d = Demos { set: demos, dapg: &f.dapg };
        self.train_phase(Phase::Finetune, self.all_variations(), f.steps, Some(&gen), Some(d), None, true)
    }

    pub fn final_eval(&self) -> Result<EvalTable> {
        self.eval_phase(Phase::FinalEval, Phase::Finetune, &self.cfg.final_eval)
    }
}

/// The ⌊n/2⌋ variations of lowest success in `mode`, ties broken by the other mode's success,
/// then by suite order; ascending.
fn lower_half(rows: &[VariationEval], mode: crate::training::EvalMode) -> Vec<usize> {
    let other = |r: &VariationEval| {
        let m = if mode == crate::training::EvalMode::Deterministic { r.stochastic } else { r.deterministic };
        m.map_or(r.success_rate, |m| m.success_rate)
    };
    let mut sorted: Vec<&VariationEval> = rows.iter().collect();
    sorted.sort_by(|a, b| {
        a.success_rate
            .total_cmp(&b.success_rate)
            .then(other(a).total_cmp(&other(b)))
            .then(a.variation.cmp(&b.variation))
    });
    let mut picked: Vec<usize> = sorted[..rows.len() / 2].iter().map(|r| r.variation).collect();
    picked.sort_unstable();
    picked
}

/// A run's `[partition] features` file, read and matched to the suite before the first phase
/// (not after hours of generalist): it exists, parses and has a row for every object.
fn check_feature_file(cfg: &RunConfig, suite: &FaucetSuite) -> Result<()> {
    if cfg.partition.features.as_os_str().is_empty() {
        return Ok(());
    }
    let ids: Vec<String> = suite.variations.iter().map(|v| v.id.clone()).collect();
    features_from_file(&cfg.partition.features, &ids).map(|_| ())
}

/// The rows of a features file for these ids, in their order; a missing id is an error.
fn features_from_file(path: &Path, ids: &[String]) -> Result<Vec<Vec<f64>>> {
    let t = crate::feature_file::load(path).context("[partition] features")?;
    ids.iter()
        .map(|id| {
            let row = t.ids.iter().position(|x| x == id).with_context(|| {
                format!(
                    "[partition] features: {} has no row for {id} (ids must match the suite's)",
                    path.display()
                )
            })?;
            Ok(t.points.row(row).to_vec())
        })
        .collect()
}

fn table_csv(t: &EvalTable, suite: &FaucetSuite) -> String {
    let mut s = String::from(
        "variation,id,family,episodes,success_rate,mean_return,success_deterministic,success_stochastic\n",
    );
    let opt = |m: Option<crate::training::ModeEval>| m.map_or(String::new(), |m| m.success_rate.to_string());
    for r in &t.rows {
        let family = suite.variations[r.variation].info.as_ref().map_or("", |i| i.family.name());
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r.variation,
            r.id,
            family,
            r.episodes,
            r.success_rate,
            r.mean_return,
            opt(r.deterministic),
            opt(r.stochastic)
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::training::{EvalMode, ModeEval};

    #[test]
    fn the_lower_half_breaks_ties_at_zero_by_the_other_mode() {
        // Six variations, four at 0% with the mean action: a strict below-median rule (median 0)
        // selects none; the lower half takes the three worst by sampled success.
        let rows = |mode: EvalMode| -> Vec<VariationEval> {
            let table = [(0.0, 0.5), (0.0, 0.1), (0.3, 0.0), (0.0, 0.1), (0.0, 0.9), (0.6, 0.6)];
            let eval = |v: usize, d: f64, s: f64| VariationEval {
                variation: v,
                id: format!("f{v}"),
                episodes: 10,
                success_rate: if mode == EvalMode::Deterministic { d } else { s },
                mean_return: 0.0,
                deterministic: Some(ModeEval { success_rate: d, mean_return: 0.0 }),
                stochastic: Some(ModeEval { success_rate: s, mean_return: 0.0 }),
            };
            table.iter().enumerate().map(|(v, &(d, s))| eval(v, d, s)).collect()
        };
        assert_eq!(lower_half(&rows(EvalMode::Deterministic), EvalMode::Deterministic), vec![0, 1, 3]);
        assert_eq!(lower_half(&rows(EvalMode::Stochastic), EvalMode::Stochastic), vec![1, 2, 3]);
    }
}
