//! The run config's sections, one type per TOML table, each with the paper's defaults.

use crate::features::Encoder;
use crate::training::PlateauTest;
use anyhow::Result;
use gsl_env::faucet::{FaucetSuite, SuiteVersion};
use gsl_partition::Method;
use gsl_rl::dapg::DapgConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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

impl Selection {
    /// The most variations this rule can select from `n`, and why, in words: the one bound
    /// `[partition] k` is checked against (at load for a generated suite, whose size is known,
    /// and when an objects folder is loaded).
    pub fn most(self, n: usize) -> (usize, &'static str) {
        match self {
            Selection::All => (n, "selection = \"all\" takes all of them"),
            Selection::BelowMedian => (n / 2, "at most half of them can be below the median"),
            Selection::LowerHalf => (n / 2, "the lower half is half of them"),
        }
    }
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
