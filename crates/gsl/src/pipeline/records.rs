//! The records a run writes and reads back: Table 1 statistics, evaluation tables, the
//! partition, each specialist's result, the demos' provenance and the run's summary. Each is
//! one JSON file of the run directory (see [`super::layout`]), checksummed and range-checked.

use crate::fsio::read_json;
use crate::training::VariationEval;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The paper's Table 1 over a per-variation success table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuccessStats {
    pub count: usize,
    pub mean: f64,
    pub median: f64,
    pub max: f64,
    pub min: f64,
    pub upper_quartile: f64,
    pub lower_quartile: f64,
}

impl SuccessStats {
    /// Quartiles by linear interpolation between order statistics (numpy's default).
    pub fn of(rates: &[f64]) -> SuccessStats {
        let mut s = rates.to_vec();
        s.sort_by(f64::total_cmp);
        let q = |p: f64| {
            if s.is_empty() {
                return f64::NAN;
            }
            let x = p * (s.len() - 1) as f64;
            let (i, f) = (x.floor() as usize, x - x.floor());
            s[i] + f * (s[(i + 1).min(s.len() - 1)] - s[i])
        };
        SuccessStats {
            count: s.len(),
            mean: s.iter().sum::<f64>() / s.len().max(1) as f64,
            median: q(0.5),
            max: q(1.0),
            min: q(0.0),
            upper_quartile: q(0.75),
            lower_quartile: q(0.25),
        }
    }
}

/// A per-variation evaluation with its statistics (`eval/` and `final-eval/`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalTable {
    pub rows: Vec<VariationEval>,
    /// Statistics of the acting mode (`mode`).
    pub stats: SuccessStats,
    #[serde(default)]
    pub mode: Option<crate::training::EvalMode>,
    /// Table 1 in each mode (absent in tables written before both were kept).
    #[serde(default)]
    pub stats_deterministic: Option<SuccessStats>,
    #[serde(default)]
    pub stats_stochastic: Option<SuccessStats>,
}

impl EvalTable {
    /// The table is whole: rows, each variation once and inside a suite of `n` (when known),
    /// rates in [0, 1]. An edited or damaged `table.json` is an error, not an index panic.
    pub fn check(&self, n: Option<usize>) -> Result<()> {
        if self.rows.is_empty() {
            bail!("no rows");
        }
        let mut seen = std::collections::BTreeSet::new();
        for r in &self.rows {
            if n.is_some_and(|n| r.variation >= n) {
                bail!("variation {} is outside the suite of {}", r.variation, n.unwrap_or(0));
            }
            if !seen.insert(r.variation) {
                bail!("variation {} appears twice", r.variation);
            }
            if !(0.0..=1.0).contains(&r.success_rate) {
                bail!("variation {}: success rate {} is not in [0, 1]", r.variation, r.success_rate);
            }
        }
        Ok(())
    }

    pub fn new(rows: Vec<VariationEval>, mode: crate::training::EvalMode) -> EvalTable {
        let rates: Vec<f64> = rows.iter().map(|r| r.success_rate).collect();
        let of = |f: fn(&VariationEval) -> Option<crate::training::ModeEval>| {
            let r: Option<Vec<f64>> = rows.iter().map(|r| f(r).map(|m| m.success_rate)).collect();
            r.map(|r| SuccessStats::of(&r))
        };
        EvalTable {
            stats: SuccessStats::of(&rates),
            mode: Some(mode),
            stats_deterministic: of(|r| r.deterministic),
            stats_stochastic: of(|r| r.stochastic),
            rows,
        }
    }
    pub fn rate(&self, variation: usize) -> Option<f64> {
        self.rows.iter().find(|r| r.variation == variation).map(|r| r.success_rate)
    }
    /// Mean success over some variations.
    pub fn mean_over(&self, variations: &[usize]) -> f64 {
        let r: Vec<f64> = variations.iter().filter_map(|&v| self.rate(v)).collect();
        r.iter().sum::<f64>() / r.len().max(1) as f64
    }
}

/// What the partition phase decided.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PartitionRecord {
    /// Where the features came from: the encoder's name or the features file.
    pub features: String,
    /// The generalist's median success rate that selection compared against.
    pub median: f64,
    /// Selected variations (suite indices), in suite order.
    pub selected: Vec<usize>,
    pub selected_ids: Vec<String>,
    pub method: String,
    pub k: usize,
    /// Group of each selected variation.
    pub labels: Vec<usize>,
    /// Suite indices of each group.
    pub groups: Vec<Vec<usize>>,
    pub cost: f64,
    /// The selected variations' features after normalisation and PCA (the plane the report plots).
    pub reduced: Vec<Vec<f64>>,
    pub explained_variance_ratio: Option<Vec<f64>>,
}

/// One specialist's result (`specialist-K/result.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpecialistRecord {
    pub index: usize,
    pub variations: Vec<usize>,
    pub steps: u64,
    pub eval: Vec<VariationEval>,
    pub mean_success: f64,
}

/// Provenance of the demo set (`demos/demos.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemoProvenance {
    pub variations: Vec<DemoRecord>,
}

/// Where one variation's demonstrations came from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemoRecord {
    pub variation: usize,
    pub id: String,
    /// "specialist-K" or "generalist".
    pub source: String,
    pub episodes: usize,
    pub samples: usize,
    /// How the source policy acted: demonstrations are its mean actions ("deterministic").
    #[serde(default)]
    pub mode: Option<crate::training::EvalMode>,
}

/// The numbers a run ends with (printed by `gsl run`, read by the report and `gsl experiment`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    pub generalist: SuccessStats,
    pub selected: usize,
    pub group_sizes: Vec<usize>,
    /// Mean success on the selected variations: generalist, specialists, fine-tuned policy.
    pub selected_generalist: f64,
    pub selected_specialists: f64,
    /// Each specialist's mean success on its own group.
    pub specialist_success: Vec<f64>,
    /// After the fine-tune (absent when an experiment arm stops at the specialists).
    pub selected_final: Option<f64>,
    pub final_all: Option<SuccessStats>,
    pub demo_episodes: Option<usize>,
}

/// Mean success of the specialists over every variation they own (each variation counts once).
pub fn specialists_mean<'a>(records: impl IntoIterator<Item = &'a SpecialistRecord>) -> f64 {
    let rates: Vec<f64> = records.into_iter().flat_map(|s| s.eval.iter().map(|r| r.success_rate)).collect();
    rates.iter().sum::<f64>() / rates.len().max(1) as f64
}

impl PartitionRecord {
    /// The record is whole: k non-empty groups of variations inside a suite of `n` (when
    /// known), one label per selected variation.
    pub fn check(&self, n: Option<usize>, k: usize) -> Result<()> {
        if self.groups.len() != k || self.k != k {
            bail!("{} groups (k = {}), but the run's k is {k}", self.groups.len(), self.k);
        }
        if let Some(g) = self.groups.iter().position(|g| g.is_empty()) {
            bail!("group {g} is empty");
        }
        if self.labels.len() != self.selected.len() || self.labels.iter().any(|&l| l >= k) {
            bail!("labels do not match the selected variations and k");
        }
        if let Some(n) = n {
            if let Some(v) = self.groups.iter().flatten().chain(&self.selected).find(|&&v| v >= n) {
                bail!("variation {v} is outside the suite of {n}");
            }
        }
        Ok(())
    }
}

/// Reads a result file and checks it, naming the file when it is damaged.
pub(crate) fn read_checked<T: for<'de> Deserialize<'de>>(
    path: &Path,
    check: impl FnOnce(&T) -> Result<()>,
) -> Result<T> {
    let value: T = read_json(path)?;
    check(&value).map_err(|e| {
        anyhow::anyhow!("{}: damaged ({e}); remove the phase's DONE file to redo it", path.display())
    })?;
    Ok(value)
}
