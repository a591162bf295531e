//! The configuration of a GSL run: one TOML file, every field with a default, unknown keys
//! rejected with their name. `RunConfig::preset` gives the two built-in starting points.

use crate::features::Encoder;
use crate::training::PlateauTest;
use anyhow::{bail, Context, Result};
use gsl_env::faucet::{FaucetSuite, SuiteVersion, TaskConfig};
use gsl_partition::Method;
use gsl_rl::dapg::DapgConfig;
use gsl_rl::PpoConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// A 20-faucet suite and small budgets: every phase does real work in a few minutes.
    Quick,
    /// The paper's scale: 60 faucets, 3M-step generalist, 4 specialists of 1M steps.
    Paper,
}

/// Which variations get specialists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// Success rate strictly below the median of the generalist's table (the paper: 29 of 60).
    #[default]
    BelowMedian,
    /// The ⌊n/2⌋ variations of lowest success: below the median with ties at it broken by the
    /// other evaluation mode's success, then by suite order. For a weak generalist, where many
    /// variations tie at 0% and "strictly below the median" selects few or none.
    LowerHalf,
    /// Every variation.
    All,
}

/// Where the specialists' groups come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GroupsFrom {
    /// `[partition] method` on the selected variations' features.
    #[default]
    Features,
    /// The generator's true families, merged or split to k (`gsl_partition::classes::regroup`).
    Families,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuiteConfig {
    /// Number of generated faucets (ignored with `objects`).
    pub size: usize,
    /// Seed of the generated suite.
    pub seed: u64,
    /// Which generated suite (`docs/suite-v2.md`): 2 with the Panda, 1 with the fingertip
    /// unless given.
    pub version: SuiteVersion,
    /// A folder of objects in the URDF layout instead of the generated suite ("" = generated).
    pub objects: PathBuf,
    /// ManiSkill2-style metadata for `objects` (`info_faucet_train.json`: which objects, their
    /// scale, offset and switches; "" = none).
    pub objects_meta: PathBuf,
}

impl SuiteConfig {
    /// The generated suite, or the objects folder when one is given.
    pub fn load(&self) -> Result<FaucetSuite> {
        if self.objects.as_os_str().is_empty() {
            FaucetSuite::procedural(self.version, self.size, self.seed)
        } else {
            let meta = (!self.objects_meta.as_os_str().is_empty()).then_some(self.objects_meta.as_path());
            FaucetSuite::from_dir_with(&self.objects, meta)
        }
        .map_err(anyhow::Error::msg)
    }
}

impl Default for SuiteConfig {
    fn default() -> Self {
        SuiteConfig {
            size: 60,
            seed: 0,
            version: SuiteVersion::V2,
            objects: PathBuf::new(),
            objects_meta: PathBuf::new(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeneralistConfig {
    /// Environment steps at most.
    pub steps: u64,
    /// Stop early once the training return has stopped rising over the last
    /// `plateau_window` updates by `plateau_test` (see [`PlateauTest`]) with `plateau_margin`
    /// (relative); 0 turns it off.
    pub plateau_window: usize,
    pub plateau_margin: f64,
    pub plateau_test: PlateauTest,
}

impl Default for GeneralistConfig {
    /// The paper trains its generalist for 3M steps, "then plateaued": the slope test over
    /// 250 updates (1M steps) cannot stop it before 1M and does not stop a curve that rises.
    fn default() -> Self {
        GeneralistConfig {
            steps: 3_000_000,
            plateau_window: 250,
            plateau_margin: 0.05,
            plateau_test: PlateauTest::Slope,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Episodes per variation, run in each mode.
    pub episodes: u64,
    /// The mode whose success the pipeline acts on (selection, headline numbers); tables keep
    /// both. Deterministic by default: ManiSkill2-Learn, which the paper ran, evaluates the
    /// Gaussian policy's mean.
    pub mode: crate::training::EvalMode,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig { episodes: 100, mode: crate::training::EvalMode::Deterministic }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PartitionSection {
    pub selection: Selection,
    /// What the groups come from: the features (`method` on them) or the generator's families
    /// (`families`: the oracle, merged or split to k; built-in suite only).
    pub groups: GroupsFrom,
    pub method: Method,
    /// Number of specialists.
    pub k: usize,
    pub encoder: Encoder,
    /// Precomputed features (.npy with its .ids.csv, or .csv with an id column) with a row for
    /// every selected variation's id, instead of the encoder ("" = compute with `encoder`).
    pub features: PathBuf,
    /// Points sampled from each faucet's surface.
    pub points: usize,
    /// L2-normalise the features before PCA (the paper: yes).
    pub normalize: bool,
    /// PCA dimension; 0 partitions the features as they are (the paper: 2).
    pub pca_dims: usize,
    /// k-means restarts.
    pub n_init: usize,
}

impl Default for PartitionSection {
    fn default() -> Self {
        PartitionSection {
            selection: Selection::BelowMedian,
            groups: GroupsFrom::Features,
            method: Method::BalancedGreedy,
            k: 4,
            encoder: Encoder::Pointnet2,
            features: PathBuf::new(),
            points: 10_000,
            normalize: true,
            pca_dims: 2,
            n_init: 10,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpecialistConfig {
    /// Environment steps per specialist.
    pub steps: u64,
}

impl Default for SpecialistConfig {
    fn default() -> Self {
        SpecialistConfig { steps: 1_000_000 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemosConfig {
    /// Successful episodes wanted per variation.
    pub per_variation: usize,
    /// Episodes tried per variation at most.
    pub max_episodes: usize,
}

impl Default for DemosConfig {
    fn default() -> Self {
        DemosConfig { per_variation: 10, max_episodes: 50 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FinetuneConfig {
    /// Environment steps of PPO+DAPG on all variations.
    pub steps: u64,
    pub dapg: DapgConfig,
}

impl Default for FinetuneConfig {
    fn default() -> Self {
        FinetuneConfig { steps: 1_000_000, dapg: DapgConfig::default() }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ExecutorKind {
    /// Specialists as threads of this process.
    #[default]
    Local,
    /// Specialists as one `sbatch` job array on a Slurm cluster (the run directory must be on a
    /// filesystem the nodes share).
    Slurm,
}

/// Where the independent jobs (specialists) run. Not part of a run's identity: results are the
/// same whatever runs them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExecutorConfig {
    pub kind: ExecutorKind,
    /// Specialists trained at once by the local executor (0 = one per core).
    pub jobs: usize,
    pub slurm: SlurmConfig,
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        ExecutorConfig { kind: ExecutorKind::Local, jobs: 0, slurm: SlurmConfig::default() }
    }
}

/// `sbatch` settings for the Slurm executor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlurmConfig {
    /// `--partition` ("" = the cluster's default).
    pub partition: String,
    /// `--account` ("" = none).
    pub account: String,
    /// `--time`, e.g. "04:00:00" ("" = the partition's limit).
    pub time: String,
    /// `--cpus-per-task`; also the task's thread count.
    pub cpus_per_task: usize,
    /// Further `sbatch` options, one per element, e.g. ["--mem=8G", "--qos=short"].
    pub extra_args: Vec<String>,
    /// Times a failed task is resubmitted (it resumes from its own last checkpoint).
    pub max_retries: usize,
    /// Seconds between polls of squeue/sacct.
    pub poll_seconds: f64,
    /// The `gsl` the tasks run ("" = this executable).
    pub gsl: String,
}

impl Default for SlurmConfig {
    fn default() -> Self {
        SlurmConfig {
            partition: String::new(),
            account: String::new(),
            time: String::new(),
            cpus_per_task: 2,
            extra_args: Vec::new(),
            max_retries: 2,
            poll_seconds: 5.0,
            gsl: String::new(),
        }
    }
}

/// `gsl experiment`: arms compared within each seed from that seed's generalist (ignored by
/// `gsl run`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Arms run for every seed (see [`Arm`] for the names).
    pub arms: Vec<String>,
    /// Arms run for the first seed only (the secondary comparisons, where time is short).
    pub one_seed_arms: Vec<String>,
    /// Seeds (root seeds seed, seed+1, ...): each has its own generalist, evaluation and
    /// selection, shared by its arms.
    pub seeds: usize,
    /// Phase 2 (demos, DAPG fine-tune, final evaluation) at all.
    pub finetune: bool,
    /// The arms that get phase 2 (each must be in `arms` or `one_seed_arms`).
    pub finetune_arms: Vec<String>,
    /// Phase 2 for the first this many seeds (it costs about as much as the specialists).
    pub finetune_seeds: usize,
    /// Arms whose phase 2 is also run with the demo term off (`lambda0 = 0`: plain PPO for the
    /// same steps from the same generalist), the control for what the demos add.
    pub finetune_control: Vec<String>,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        let names = |a: &[&str]| a.iter().map(|s| s.to_string()).collect();
        ExperimentConfig {
            arms: names(&["random-4", "random-8", "balanced-greedy-4", "continued-selected-4"]),
            one_seed_arms: names(&[
                "random-6",
                "kmeans-4",
                "balanced-optimal-4",
                "oracle-4",
                "shape-hist-4",
                "continued-all-4",
            ]),
            seeds: 3,
            finetune: true,
            finetune_arms: names(&["random-4", "random-8", "balanced-greedy-4", "continued-selected-4"]),
            finetune_seeds: 3,
            finetune_control: names(&["balanced-greedy-4"]),
        }
    }
}

/// Which variations the continued generalist trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    Selected,
    All,
}

/// One arm of an experiment, named as in `[experiment] arms`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arm {
    /// `<method>-<k>` (random, kmeans, balanced-greedy, balanced-optimal): k specialists on a
    /// partition of the selected variations' `[partition] encoder` features.
    Partition { method: Method, k: usize },
    /// `shape-hist-<k>`: balanced-greedy on the non-learned shape descriptor.
    ShapeHist { k: usize },
    /// `oracle-<k>`: groups from the generator's true families, merged or split to k.
    Oracle { k: usize },
    /// `continued-selected-<k>` / `continued-all-<k>`: no specialists; the generalist trains on
    /// for k × `[specialist] steps` on the selected (or all) variations.
    Continued { scope: Scope, k: usize },
}

impl Arm {
    /// Specialists (or the continued generalist's budget in specialists).
    pub fn k(&self) -> usize {
        match *self {
            Arm::Partition { k, .. }
            | Arm::ShapeHist { k }
            | Arm::Oracle { k }
            | Arm::Continued { k, .. } => k,
        }
    }
}

impl std::str::FromStr for Arm {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Arm, String> {
        let bad = || {
            format!(
                "arm '{s}': expected <method>-<k> (random, kmeans, balanced-greedy, balanced-optimal), shape-hist-<k>, oracle-<k>, continued-selected-<k> or continued-all-<k>"
            )
        };
        let (m, k) = s.rsplit_once('-').ok_or_else(bad)?;
        let k: usize = k.parse().map_err(|_| bad())?;
        if k == 0 {
            return Err(format!("arm '{s}': k must be at least 1"));
        }
        Ok(match m {
            "shape-hist" => Arm::ShapeHist { k },
            "oracle" => Arm::Oracle { k },
            "continued-selected" => Arm::Continued { scope: Scope::Selected, k },
            "continued-all" => Arm::Continued { scope: Scope::All, k },
            _ => Arm::Partition { method: m.parse().map_err(|e: String| format!("{}: {e}", bad()))?, k },
        })
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Arm::Partition { method, k } => write!(f, "{method}-{k}"),
            Arm::ShapeHist { k } => write!(f, "shape-hist-{k}"),
            Arm::Oracle { k } => write!(f, "oracle-{k}"),
            Arm::Continued { scope: Scope::Selected, k } => write!(f, "continued-selected-{k}"),
            Arm::Continued { scope: Scope::All, k } => write!(f, "continued-all-{k}"),
        }
    }
}

/// A whole GSL-PCD run. Defaults are the paper's (`Preset::Paper`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Root seed: each phase and each specialist draws from its own named stream of it.
    pub seed: u64,
    pub suite: SuiteConfig,
    pub task: TaskConfig,
    /// PPO for the generalist, the specialists and the fine-tune.
    pub ppo: PpoConfig,
    pub generalist: GeneralistConfig,
    pub eval: EvalConfig,
    pub partition: PartitionSection,
    pub specialist: SpecialistConfig,
    pub demos: DemosConfig,
    pub finetune: FinetuneConfig,
    pub final_eval: EvalConfig,
    pub executor: ExecutorConfig,
    pub experiment: ExperimentConfig,
}

impl RunConfig {
    pub fn preset(p: Preset) -> RunConfig {
        match p {
            Preset::Paper => RunConfig::default(),
            Preset::Quick => {
                // The fingertip: the Panda at 500 Hz is ~5x slower per sample, and this preset
                // is the few-minutes demonstration (the Panda quick run would take ~30 min).
                let mut c = RunConfig {
                    task: TaskConfig::for_agent(gsl_env::faucet::task::AgentKind::Fingertip),
                    ..RunConfig::default()
                };
                c.suite.version = SuiteVersion::V1;
                c.suite.size = 20;
                c.generalist =
                    GeneralistConfig { steps: 400_000, plateau_window: 0, ..GeneralistConfig::default() };
                c.eval.episodes = 20;
                c.partition.k = 3;
                c.partition.points = 4_000;
                c.specialist.steps = 120_000;
                c.demos = DemosConfig { per_variation: 5, max_episodes: 20 };
                c.finetune.steps = 200_000;
                c.final_eval.episodes = 20;
                let names = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
                c.experiment = ExperimentConfig {
                    arms: names(&["random-3", "balanced-greedy-3", "continued-selected-3"]),
                    one_seed_arms: names(&[
                        "random-5",
                        "kmeans-3",
                        "balanced-optimal-3",
                        "oracle-3",
                        "shape-hist-3",
                    ]),
                    seeds: 2,
                    finetune: true,
                    finetune_arms: names(&["random-3", "balanced-greedy-3", "continued-selected-3"]),
                    finetune_seeds: 2,
                    finetune_control: names(&["balanced-greedy-3"]),
                };
                c
            }
        }
    }

    /// `base` with the keys of a TOML file over it; an unknown key is an error naming it.
    pub fn load_over(base: RunConfig, path: &Path) -> Result<RunConfig> {
        let user = read_toml(path)?;
        Self::table_over(base, user).with_context(|| path.display().to_string())
    }

    pub fn parse_over(base: RunConfig, text: &str) -> Result<RunConfig> {
        let user = parse_toml(text)?;
        Self::table_over(base, user)
    }

    /// A run directory's `config.toml` (see [`legacy_task_agent`]).
    pub fn parse_saved(text: &str) -> Result<RunConfig> {
        let mut user = parse_toml(text)?;
        legacy_task_agent(&mut user);
        legacy_plateau_test(&mut user);
        legacy_suite_version(&mut user);
        Self::table_over(RunConfig::default(), user)
    }

    /// `base` with a parsed user table over it (see [`merge_user`]), validated.
    pub fn table_over(base: RunConfig, user: toml::Table) -> Result<RunConfig> {
        let cfg = layered(&base, user)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Every arm of the experiment with the seeds it runs for (`arms` for all, then
    /// `one_seed_arms` for the first; an arm in both runs for all), each name checked.
    /// `finetune_arms` and `finetune_control` apply to the arms that run; a name there need not
    /// be one of them (a config may narrow `arms` and keep the defaults).
    pub fn arms(&self) -> Result<Vec<(Arm, usize)>> {
        let e = &self.experiment;
        if e.arms.is_empty() {
            bail!("[experiment] arms is empty");
        }
        let parse =
            |key: &str, a: &String| a.parse::<Arm>().map_err(|e| anyhow::anyhow!("[experiment] {key}: {e}"));
        let mut out: Vec<(Arm, usize)> = Vec::new();
        for (key, names, seeds) in [("arms", &e.arms, e.seeds), ("one_seed_arms", &e.one_seed_arms, 1)] {
            let mut here = Vec::new();
            for a in names {
                let arm = parse(key, a)?;
                if here.contains(&arm) {
                    bail!("[experiment] {key}: arm '{a}' is listed twice");
                }
                here.push(arm);
                if !out.iter().any(|(b, _)| *b == arm) {
                    out.push((arm, seeds));
                }
            }
        }
        for (key, names) in [("finetune_arms", &e.finetune_arms), ("finetune_control", &e.finetune_control)] {
            for a in names {
                parse(key, a)?;
            }
        }
        Ok(out)
    }

    /// The resolved config as written to a run directory.
    pub fn to_toml(&self) -> String {
        toml_text(self)
    }

    /// Two configs describe the same run: everything but the executor (where jobs run) and the
    /// experiment's arm list (arms may be added to an experiment later).
    pub fn same_run(&self, other: &RunConfig) -> bool {
        let strip = |c: &RunConfig| RunConfig {
            executor: ExecutorConfig::default(),
            experiment: ExperimentConfig::default(),
            ..c.clone()
        };
        strip(self) == strip(other)
    }

    /// Whether the two configs train the same generalist and evaluate it the same way: the
    /// shared phases of an experiment's seed (`gsl experiment --generalist-from`). What comes
    /// after the evaluation (partition, specialists, phase 2) may differ.
    pub fn same_generalist(&self, other: &RunConfig) -> bool {
        (self.seed, &self.suite, &self.task, &self.ppo, &self.generalist, &self.eval)
            == (other.seed, &other.suite, &other.task, &other.ppo, &other.generalist, &other.eval)
    }

    /// The suite can yield k variations for the specialists under the selection rule.
    pub fn check_suite(&self, suite: &FaucetSuite) -> Result<()> {
        let n = suite.len();
        let (most, rule) = match self.partition.selection {
            Selection::All => (n, "selection = \"all\" takes all of them"),
            Selection::BelowMedian => (n / 2, "at most half of them can be below the median"),
            Selection::LowerHalf => (n / 2, "the lower half is half of them"),
        };
        if most < self.partition.k {
            let from = if self.suite.objects.as_os_str().is_empty() {
                "the generated suite".to_string()
            } else {
                self.suite.objects.display().to_string()
            };
            bail!(
                "{from} has {n} objects and {rule}: fewer than [partition] k = {} specialists; add objects, lower k or change [partition] selection",
                self.partition.k
            );
        }
        Ok(())
    }

    pub fn validate(&self) -> Result<()> {
        self.ppo.validate().map_err(|e| anyhow::anyhow!("[ppo] {e}"))?;
        self.task.validate().map_err(|e| anyhow::anyhow!("[task] {e}"))?;
        let checks = [
            (
                self.suite.size > 0 || !self.suite.objects.as_os_str().is_empty(),
                "[suite] size must be at least 1",
            ),
            (self.generalist.steps > 0, "[generalist] steps must be at least 1"),
            (self.eval.episodes > 0, "[eval] episodes must be at least 1"),
            (self.final_eval.episodes > 0, "[final_eval] episodes must be at least 1"),
            (self.partition.k > 0, "[partition] k must be at least 1"),
            (
                self.suite.size <= gsl_env::faucet::generator::MAX_SUITE_SIZE,
                "[suite] size must be at most 10,000",
            ),
            (
                self.suite.version != SuiteVersion::V2
                    || !self.suite.objects.as_os_str().is_empty()
                    || (self.suite.seed == gsl_env::faucet::generator::V2_SEED
                        && self.suite.size <= gsl_env::faucet::generator::V2_COUNT),
                "[suite] version 2 is curated for seed 0 and at most 60 faucets (set version = 1 for other suites)",
            ),
            (
                (16..=1_000_000).contains(&self.partition.points),
                "[partition] points must be between 16 and 1,000,000",
            ),
            (
                (1..=10_000).contains(&self.partition.n_init),
                "[partition] n_init must be between 1 and 10,000",
            ),
            (self.partition.pca_dims <= 1024, "[partition] pca_dims must be at most 1024 (0 = no PCA)"),
            (self.eval.episodes <= 1_000_000, "[eval] episodes must be at most 1,000,000"),
            (self.final_eval.episodes <= 1_000_000, "[final_eval] episodes must be at most 1,000,000"),
            (self.specialist.steps > 0, "[specialist] steps must be at least 1"),
            (self.demos.per_variation > 0, "[demos] per_variation must be at least 1"),
            (
                self.demos.max_episodes >= self.demos.per_variation,
                "[demos] max_episodes must be at least per_variation",
            ),
            (self.finetune.steps > 0, "[finetune] steps must be at least 1"),
            (
                self.generalist.plateau_margin.is_finite() && self.generalist.plateau_margin >= 0.0,
                "[generalist] plateau_margin must be a non-negative number",
            ),
            (
                self.executor.slurm.poll_seconds.is_finite()
                    && (0.05..=86_400.0).contains(&self.executor.slurm.poll_seconds),
                "[executor.slurm] poll_seconds must be a number of seconds from 0.05 to 86400 (a day)",
            ),
            (
                self.suite.objects_meta.as_os_str().is_empty() || !self.suite.objects.as_os_str().is_empty(),
                "[suite] objects_meta names the metadata of an objects folder: set objects too",
            ),
            (
                self.generalist.plateau_test != PlateauTest::Slope
                    || self.generalist.plateau_window == 0
                    || self.generalist.plateau_window >= 3,
                "[generalist] plateau_window must be 0 (off) or at least 3 with plateau_test = \"slope\"",
            ),
        ];
        if let Some((_, msg)) = checks.iter().find(|(ok, _)| !ok) {
            bail!("{msg}");
        }
        self.finetune.dapg.validate().map_err(|e| anyhow::anyhow!("[finetune.dapg] {e}"))?;
        if self.suite.objects.as_os_str().is_empty() {
            // The generated suite's size is known now: check k against what the selection yields.
            let n = self.suite.size;
            let most = match self.partition.selection {
                Selection::All => n,
                Selection::BelowMedian | Selection::LowerHalf => n / 2,
            };
            if most < self.partition.k {
                bail!(
                    "[partition] k = {} is more than the {most} variations selection = {} can give from [suite] size = {n}",
                    self.partition.k,
                    match self.partition.selection {
                        Selection::All => "\"all\"",
                        Selection::BelowMedian => "\"below-median\"",
                        Selection::LowerHalf => "\"lower-half\"",
                    }
                );
            }
        }
        self.arms()?;
        if self.experiment.seeds == 0 {
            bail!("[experiment] seeds must be at least 1");
        }
        Ok(())
    }
}

/// Largest config file read: a resolved config is about 4 KiB; 16 MiB leaves room for any
/// hand-written list of arms, and keeps `--config /dev/zero` from filling memory.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// A TOML file as a table; an error names the file (and the line, see [`parse_toml`]).
pub fn read_toml(path: &Path) -> Result<toml::Table> {
    let text = gsl_io::read_text_capped(path, MAX_CONFIG_BYTES)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    parse_toml(&text).with_context(|| path.display().to_string())
}

/// `user`'s keys over `base` (see [`merge_user`]), read back as a `T`: the one way a config
/// file, a run directory's `config.toml` and the command line's flags become settings. An
/// unknown key or a wrong type is an error naming it (the types deny unknown fields).
pub fn layered<T: Serialize + serde::de::DeserializeOwned>(base: &T, user: toml::Table) -> Result<T> {
    let mut table = toml::Table::try_from(base).expect("settings serialise to TOML");
    merge_user(&mut table, user);
    toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("{}", e.message()))
}

/// A TOML document as a table; an error says the line and shows it (the parser's own message
/// does not name the key: "number too large to fit in target type").
pub fn parse_toml(text: &str) -> Result<toml::Table> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let at = e.span().map(|s| s.start.min(text.len()));
        match at {
            Some(at) => {
                let line = text[..at].matches('\n').count() + 1;
                let whole = text.lines().nth(line - 1).unwrap_or("").trim();
                // A line is shown, not echoed: at most 80 characters of it.
                let shown: String = match whole.char_indices().nth(80) {
                    Some((cut, _)) => format!("{}…", &whole[..cut]),
                    None => whole.to_string(),
                };
                anyhow::anyhow!("not valid TOML: line {line} (`{shown}`): {}", e.message())
            }
            None => anyhow::anyhow!("not valid TOML: {}", e.message()),
        }
    })
}

/// Puts a user's config over `base`: a `[task] agent` in `user` first resets `base`'s task to
/// that agent's defaults (the fingertip and the Panda differ in controller, observation,
/// substeps), then `user`'s keys go over, table by table.
pub fn merge_user(base: &mut toml::Table, user: toml::Table) {
    let agent = user.get("task").and_then(|t| t.get("agent")).and_then(|a| a.as_str());
    let kind = agent.and_then(|a| gsl_env::faucet::task::AgentKind::ALL.into_iter().find(|k| k.name() == a));
    if let Some(kind) = kind {
        let defaults = toml::Table::try_from(TaskConfig::for_agent(kind)).expect("serialisable");
        base.insert("task".into(), toml::Value::Table(defaults));
        // The agent's suite too, unless the config names one.
        if let Some(toml::Value::Table(suite)) = base.get_mut("suite") {
            suite.insert("version".into(), toml::Value::Integer(kind.default_suite().number().into()));
        }
    }
    merge_toml(base, user);
}

/// A run directory's saved config: one whose `[task]` has no `agent` was written before the Panda
/// task existed and means the fingertip task it was made with.
pub fn legacy_task_agent(saved: &mut toml::Table) {
    let task = saved.entry("task").or_insert_with(|| toml::Value::Table(Default::default()));
    if let toml::Value::Table(t) = task {
        if !t.contains_key("agent") {
            t.insert("agent".into(), toml::Value::String("fingertip".into()));
        }
    }
}

/// A run directory's saved config whose `[generalist]` has no `plateau_test` was made before the
/// slope test existed and stops by the halves test it was made with.
pub fn legacy_plateau_test(saved: &mut toml::Table) {
    if let Some(toml::Value::Table(g)) = saved.get_mut("generalist") {
        if !g.contains_key("plateau_test") {
            g.insert("plateau_test".into(), toml::Value::String("halves".into()));
        }
    }
}

/// A run directory's saved config whose `[suite]` has no `version` was made before version 2 and
/// ran on version 1.
pub fn legacy_suite_version(saved: &mut toml::Table) {
    if let Some(toml::Value::Table(suite)) = saved.get_mut("suite") {
        suite.entry("version").or_insert(toml::Value::Integer(1));
    }
}

/// Puts `user`'s keys over `base`, table by table (what every gsl config file does to its defaults).
pub fn merge_toml(base: &mut toml::Table, user: toml::Table) {
    for (k, v) in user {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge_toml(b, u),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A config as TOML text, every f32 value written as its shortest decimal (`gamma = 0.99`, not
/// the `0.9900000095367432` of the same f32 widened to f64). The one writer of config files
/// (`gsl run`, `gsl train`, `--print-config`); reading the text back gives the same config.
pub fn toml_text(config: &impl Serialize) -> String {
    fn shorten(v: &mut toml::Value) {
        match v {
            toml::Value::Float(f) => {
                let narrow = *f as f32;
                if f.is_finite() && f64::from(narrow) == *f {
                    if let Ok(short) = narrow.to_string().parse::<f64>() {
                        *f = short;
                    }
                }
            }
            toml::Value::Array(items) => items.iter_mut().for_each(shorten),
            toml::Value::Table(table) => table.iter_mut().for_each(|(_, v)| shorten(v)),
            _ => {}
        }
    }
    let mut value = toml::Value::try_from(config).expect("serialisable");
    shorten(&mut value);
    toml::to_string_pretty(&value).expect("serialisable")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_round_trip_through_toml() {
        for p in [Preset::Quick, Preset::Paper] {
            let c = RunConfig::preset(p);
            let back = RunConfig::parse_over(RunConfig::default(), &c.to_toml()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn agent_key_brings_that_agents_defaults_and_old_run_configs_mean_the_fingertip() {
        use gsl_env::faucet::task::{AgentKind, ObsMode};
        use gsl_env::panda::Controller;
        // A user's config without an agent: the base's (the paper preset: the Panda).
        let c = RunConfig::parse_over(RunConfig::default(), "[task]\nmax_steps = 100\n").unwrap();
        assert_eq!((c.task.agent, c.task.substeps, c.task.max_steps), (AgentKind::Panda, 25, 100));
        // Naming the fingertip switches every agent-dependent default, keys given still win.
        let c = RunConfig::parse_over(RunConfig::default(), "[task]\nagent = \"fingertip\"\nsubsteps = 7\n")
            .unwrap();
        assert_eq!(c.task.controller, Controller::PdEeDeltaPos);
        assert_eq!((c.task.obs, c.task.substeps), (ObsMode::Privileged, 7));
        // A run directory's config.toml written before the Panda task (no agent key): fingertip.
        let mut old = RunConfig::preset(Preset::Quick).to_toml();
        for key in ["agent", "obs", "controller", "object_yaw", "qpos_noise", "arm_colliders"] {
            old = old.lines().filter(|l| !l.starts_with(&format!("{key} ="))).collect::<Vec<_>>().join("\n");
        }
        let saved = RunConfig::parse_saved(&old).unwrap();
        assert_eq!(saved, RunConfig::preset(Preset::Quick));
        // An invalid combination or an unknown agent is an error naming the valid ones.
        let e = RunConfig::parse_over(RunConfig::default(), "[task]\ncontroller = \"pd_ee_delta_pos\"\n")
            .unwrap_err();
        assert!(format!("{e:#}").contains("valid: pd_ee_delta_pose, pd_joint_delta_pos"), "{e:#}");
        let e = RunConfig::parse_over(RunConfig::default(), "[task]\nagent = \"ur5\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("panda") && format!("{e:#}").contains("fingertip"), "{e:#}");
    }

    #[test]
    fn the_paper_preset_stops_by_slope_and_old_run_configs_by_halves() {
        let paper = RunConfig::preset(Preset::Paper);
        assert_eq!(paper.generalist.plateau_test, PlateauTest::Slope);
        // A run directory's config.toml from before the slope test: the halves test it ran with.
        let old: String = paper
            .to_toml()
            .lines()
            .filter(|l| !l.starts_with("plateau_test ="))
            .collect::<Vec<_>>()
            .join("\n");
        assert_eq!(RunConfig::parse_saved(&old).unwrap().generalist.plateau_test, PlateauTest::Halves);
        // A user's config without the key takes the preset's.
        let c = RunConfig::parse_over(paper.clone(), "[generalist]\nplateau_window = 10\n").unwrap();
        assert_eq!(c.generalist.plateau_test, PlateauTest::Slope);
        let e = RunConfig::parse_over(paper, "[generalist]\nplateau_window = 2\n").unwrap_err();
        assert!(format!("{e:#}").contains("plateau_window"), "{e:#}");
    }

    #[test]
    fn out_of_range_values_from_the_hostile_round_are_named() {
        for (toml, key) in [
            ("[executor.slurm]\npoll_seconds = inf\n", "poll_seconds"),
            ("[executor.slurm]\npoll_seconds = 0.0\n", "poll_seconds"),
            ("[suite]\nobjects_meta = \"meta.json\"\n", "objects_meta"),
            ("[ppo]\ninit_log_std = 100.0\n", "init_log_std"),
            ("[task]\neffector_start = [1e30, 0.0, 0.0]\n", "effector_start"),
            ("[task]\nxy_noise = 1e30\n", "xy_noise"),
            ("[task]\nyaw_noise = 7.0\n", "yaw_noise"),
        ] {
            let e = RunConfig::parse_over(RunConfig::default(), toml).unwrap_err();
            assert!(format!("{e:#}").contains(key), "{toml}: {e:#}");
        }
    }

    #[test]
    fn a_bad_line_is_shown_cut_not_echoed_whole() {
        let long = format!("seed = {}\n", "9".repeat(5_000_000));
        let e = format!("{:#}", parse_toml(&long).unwrap_err());
        assert!(e.contains("line 1") && e.len() < 1_000, "{} bytes", e.len());
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = RunConfig::parse_over(RunConfig::default(), "[specialist]\nstep = 5\n").unwrap_err();
        assert!(format!("{e:#}").contains("unknown field `step`"), "{e:#}");
        let e = RunConfig::parse_over(RunConfig::default(), "sed = 1\n").unwrap_err();
        assert!(format!("{e:#}").contains("unknown field `sed`"), "{e:#}");
        let e =
            RunConfig::parse_over(RunConfig::default(), "[partition]\nmethod = \"spectral\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("spectral"), "{e:#}");
    }

    #[test]
    fn keys_override_the_base_and_the_rest_stays() {
        let c = RunConfig::parse_over(RunConfig::preset(Preset::Quick), "[partition]\nk = 2\n").unwrap();
        assert_eq!(c.partition.k, 2);
        assert_eq!(c.suite.size, 20);
    }

    #[test]
    fn arms_parse_and_bad_ones_are_named() {
        let a: Arm = "balanced-greedy-4".parse().unwrap();
        assert_eq!(a, Arm::Partition { method: Method::BalancedGreedy, k: 4 });
        for name in [
            "balanced-greedy-4",
            "random-8",
            "shape-hist-4",
            "oracle-4",
            "continued-selected-4",
            "continued-all-8",
        ] {
            assert_eq!(name.parse::<Arm>().unwrap().to_string(), name);
        }
        assert_eq!("continued-all-8".parse::<Arm>().unwrap(), Arm::Continued { scope: Scope::All, k: 8 });
        for bad in ["random", "spectral-4", "kmeans-0", "kmeans-x", "oracle-", "continued-4"] {
            let e =
                RunConfig::parse_over(RunConfig::default(), &format!("[experiment]\narms = [\"{bad}\"]\n"))
                    .unwrap_err();
            assert!(format!("{e:#}").contains(bad), "{e:#}");
        }
        for (text, needle) in [
            ("arms = [\"random-4\", \"random-4\"]", "arms: arm 'random-4' is listed twice"),
            ("finetune_arms = [\"oracle\"]", "finetune_arms: arm 'oracle'"),
            ("finetune_control = [\"random-x\"]", "finetune_control: arm 'random-x'"),
        ] {
            let e =
                RunConfig::parse_over(RunConfig::default(), &format!("[experiment]\n{text}\n")).unwrap_err();
            assert!(format!("{e:#}").contains(needle), "{e:#}");
        }
        // A config written before one_seed_arms: its arms run for every seed, the default
        // one-seed arms it also lists do too.
        let c = RunConfig::parse_over(
            RunConfig::default(),
            "[experiment]\narms = [\"random-4\", \"random-6\"]\nseeds = 2\n",
        )
        .unwrap();
        let arms = c.arms().unwrap();
        assert_eq!(arms[1], (Arm::Partition { method: Method::Random, k: 6 }, 2));
        assert!(arms.contains(&(Arm::Oracle { k: 4 }, 1)));
    }
}
