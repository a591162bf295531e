//! The experiment's records: what each finished generalist and arm writes under `results/`, and
//! the summaries built from them.

use crate::pipeline::config::ArmRun;
use crate::pipeline::stats::Interval;
use crate::pipeline::SuccessStats;
use crate::training::VariationEval;
use serde::{Deserialize, Serialize};

/// Success in both evaluation modes (same episode seeds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Modes {
    pub deterministic: f64,
    pub stochastic: f64,
}

impl Modes {
    pub(super) fn of(r: &VariationEval) -> Modes {
        Modes {
            deterministic: r.deterministic.map_or(r.success_rate, |m| m.success_rate),
            stochastic: r.stochastic.map_or(r.success_rate, |m| m.success_rate),
        }
    }
    pub(super) fn get(&self, deterministic: bool) -> f64 {
        if deterministic {
            self.deterministic
        } else {
            self.stochastic
        }
    }
}

/// One seed's generalist: `results/generalist/seed-<s>.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GeneralistRecord {
    pub seed: u64,
    pub root_seed: u64,
    /// Steps it trained (the plateau rule may stop it before `[generalist] steps`).
    pub steps: u64,
    pub deterministic: SuccessStats,
    pub stochastic: SuccessStats,
    /// Faucets under 50% success with sampled actions.
    pub under_half_stochastic: usize,
    pub selected: Vec<String>,
    /// Wall time of training and evaluation (the invocations that ran them; time before a kill
    /// is not counted).
    pub wall_s: f64,
}

/// One selected faucet in one arm and seed.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaucetScore {
    pub id: String,
    pub family: Option<String>,
    /// Its group (specialist index; 0 for the continued generalist).
    pub group: usize,
    pub generalist: Modes,
    /// The policy trained for it: its specialist, or the continued generalist.
    pub specialist: Modes,
    pub finetuned: Option<Modes>,
}

/// One arm and seed: `results/<arm>/seed-<s>.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ArmRecord {
    pub arm: ArmRun,
    pub seed: u64,
    pub root_seed: u64,
    /// How the groups were made (method and features, or the oracle's rule).
    pub grouping: String,
    pub group_sizes: Vec<usize>,
    pub specialist_success: Vec<Modes>,
    pub faucets: Vec<FaucetScore>,
    /// Steps of each specialist (or of the continued generalist) and of the whole arm.
    pub steps_each: u64,
    pub steps_total: u64,
    pub finetune_steps: Option<u64>,
    /// Fine-tuned success over every faucet (both modes).
    pub finetuned_all: Option<Modes>,
    /// Wall time of this arm alone (after the shared generalist).
    pub wall_s: f64,
}

impl ArmRecord {
    /// The mean over its selected faucets of what `f` picks from each (None if any lacks it).
    pub(super) fn mean(&self, f: impl Fn(&FaucetScore) -> Option<Modes>) -> Option<Modes> {
        let v: Vec<Modes> = self.faucets.iter().map(f).collect::<Option<_>>()?;
        let n = v.len().max(1) as f64;
        Some(Modes {
            deterministic: v.iter().map(|m| m.deterministic).sum::<f64>() / n,
            stochastic: v.iter().map(|m| m.stochastic).sum::<f64>() / n,
        })
    }
}

/// `experiment.json`: every record and every interval of the tables.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExperimentResults {
    pub resamples: usize,
    pub generalists: Vec<GeneralistRecord>,
    pub arms: Vec<ArmSummary>,
    pub differences: Vec<Difference>,
    /// Phase 2, one row per fine-tuned arm and seed (the λ0 = 0 control included).
    pub finetune: Vec<FinetuneRow>,
    /// Does specialist success predict fine-tune success (the paper's claim)? Over the DAPG
    /// fine-tunes (not the control), mean action.
    pub finetune_prediction: Option<Prediction>,
    pub records: Vec<ArmRecord>,
}

/// What one arm's specialists reached on the selected faucets and what its fine-tuned
/// generalist kept, there and over every faucet.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinetuneRow {
    pub arm: ArmRun,
    pub seed: u64,
    pub specialists: Modes,
    pub finetuned: Modes,
    pub finetuned_all: Option<Modes>,
}

/// Correlations between specialist and fine-tuned success (mean action): over (arm, seed,
/// faucet) cells, and over the arms' means (rank).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Prediction {
    pub cells: usize,
    pub pearson_cells: f64,
    /// The same after subtracting each (seed, faucet)'s mean over the arms: whether the arm
    /// whose specialist did better there also fine-tunes better there, with how easy the
    /// faucet is taken out.
    pub pearson_within_faucet: f64,
    pub rows: usize,
    pub spearman_rows: f64,
}

/// An arm's intervals over its seeds and selected faucets.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ArmSummary {
    pub arm: ArmRun,
    pub seeds: usize,
    pub steps_total: u64,
    pub generalist: Option<Interval>,
    pub specialists_deterministic: Option<Interval>,
    pub specialists_deterministic_iqm: Option<Interval>,
    pub specialists_stochastic: Option<Interval>,
    pub specialists_stochastic_iqm: Option<Interval>,
    pub finetuned_deterministic: Option<Interval>,
    pub finetuned_stochastic: Option<Interval>,
    pub wall_s: f64,
}

/// A paired difference `a − b` over the (seed, faucet) cells both have.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Difference {
    pub name: String,
    pub a: ArmRun,
    pub b: ArmRun,
    /// "specialists" or "fine-tuned".
    pub stage: String,
    pub deterministic: Option<Interval>,
    pub stochastic: Option<Interval>,
    /// The paper's value (one seed, no interval), in success-rate units.
    pub paper: Option<f64>,
}
