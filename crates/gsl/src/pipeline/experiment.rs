//! `gsl experiment`: the paper's comparison of task partitions (its Tables 2 and 3). One
//! generalist and its evaluation are shared; every arm (method, k) and seed is a run of its own
//! under `arms/<arm>/seed-<s>/` that starts from copies of those two phases, so the arms differ
//! only in how the selected variations are split. Each arm run resumes like any run.

use super::config::{ExecutorKind, RunConfig};
use super::progress::Progress;
use super::{Run, RunSummary, DONE_FILE};
use crate::fsio::{write_atomic, write_json};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// `experiment.json`: every arm's and seed's summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExperimentResults {
    pub arms: Vec<ArmResult>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ArmResult {
    pub arm: String,
    pub seed: u64,
    pub summary: RunSummary,
}

/// Mean and sample standard deviation.
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n.max(1.0);
    let v = if x.len() > 1 { x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, v.sqrt())
}

/// Copies the regular files of `from` into a new `to`, folders (a phase's `tb/`) included.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from).with_context(|| format!("cannot read {}", from.display()))? {
        let e = e?;
        let kind = e.file_type()?;
        if kind.is_dir() {
            copy_tree(&e.path(), &to.join(e.file_name()))?;
        } else if kind.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))
                .with_context(|| format!("cannot copy {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// Copies a finished phase of the shared run into an arm's run: into a temporary folder,
/// renamed when complete, so a kill mid-copy leaves no half phase behind.
fn copy_phase(from: &Path, to: &Path) -> Result<()> {
    if to.join(DONE_FILE).exists() {
        return Ok(());
    }
    let tmp = to.with_extension("copying");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)?;
    }
    copy_tree(from, &tmp)?;
    if to.exists() {
        std::fs::remove_dir_all(to)?;
    }
    std::fs::rename(&tmp, to)?;
    Ok(())
}

pub fn run_experiment(
    dir: &Path,
    requested: Option<RunConfig>,
    progress: Progress,
    jobs: Option<usize>,
    executor: Option<ExecutorKind>,
) -> Result<String> {
    let mut shared = Run::open(&dir.join("shared"), requested, progress.clone())?;
    if let Some(j) = jobs {
        shared.cfg.executor.jobs = j;
    }
    if let Some(e) = executor {
        shared.cfg.executor.kind = e;
    }
    let base = shared.cfg.clone();
    let arms = base.arms()?;
    progress.say(&format!(
        "experiment: {} arms x {} seeds from one generalist",
        arms.len(),
        base.experiment.seeds
    ));
    shared.generalist()?;
    shared.eval()?;
    let mut results = Vec::new();
    for arm in &arms {
        for s in 0..base.experiment.seeds as u64 {
            let arm_dir = dir.join("arms").join(arm.to_string()).join(format!("seed-{s}"));
            let mut cfg = base.clone();
            cfg.partition.method = arm.method;
            cfg.partition.k = arm.k;
            cfg.seed = base.seed + s;
            progress.say(&format!("experiment: {arm}, seed {s}"));
            // The arm's run directory first (its config and marker), then the shared phases.
            let run = Run::open(&arm_dir, Some(cfg), progress.clone())?;
            std::fs::create_dir_all(arm_dir.join("phases"))?;
            for ph in ["generalist", "eval"] {
                copy_phase(&shared.phase_dir(ph), &arm_dir.join("phases").join(ph))?;
            }
            let summary = run.execute_with(base.experiment.finetune)?;
            results.push(ArmResult { arm: arm.to_string(), seed: base.seed + s, summary });
        }
    }
    write_json(&dir.join("experiment.json"), &ExperimentResults { arms: results.clone() })?;
    let md = markdown(&base, &results);
    write_atomic(&dir.join("experiment.md"), md.as_bytes())?;
    Ok(md)
}

/// "mean ± std" in %, or just the value when there is one seed (no spread to show).
fn pm(x: &[f64]) -> String {
    let (m, s) = mean_std(x);
    if x.len() == 1 {
        format!("{:.1}", 100.0 * m)
    } else {
        format!("{:.1} ± {:.1}", 100.0 * m, 100.0 * s)
    }
}

pub fn markdown(base: &RunConfig, results: &[ArmResult]) -> String {
    let mut s = String::from("# GSL-PCD experiment: task partitions compared\n\n");
    if let Some(first) = results.first() {
        let g = &first.summary.generalist;
        let _ = writeln!(
            s,
            "One generalist ({} steps) on {} variations: mean success {:.1}%, median {:.1}%; {} variations below the median are split among the specialists ({} steps each). Success rates in %, mean ± std over {} seeds; each evaluation runs {} deterministic episodes per variation.\n",
            base.generalist.steps,
            g.count,
            100.0 * g.mean,
            100.0 * g.median,
            first.summary.selected,
            base.specialist.steps,
            base.experiment.seeds,
            base.eval.episodes
        );
    }
    s.push_str("## Mean success on the selected variations (the paper's Table 2)\n\n| arm | specialists | generalist | specialists | fine-tuned |\n|---|---|---|---|---|\n");
    let mut arms: Vec<&str> = results.iter().map(|r| r.arm.as_str()).collect();
    arms.dedup();
    for arm in &arms {
        let rs: Vec<&ArmResult> = results.iter().filter(|r| r.arm == *arm).collect();
        let col = |f: &dyn Fn(&RunSummary) -> Option<f64>| -> String {
            let v: Vec<f64> = rs.iter().filter_map(|r| f(&r.summary)).collect();
            if v.is_empty() {
                "-".into()
            } else {
                pm(&v)
            }
        };
        let _ = writeln!(
            s,
            "| {arm} | {} | {} | {} | {} |",
            rs[0].summary.group_sizes.len(),
            col(&|r| Some(r.selected_generalist)),
            col(&|r| Some(r.selected_specialists)),
            col(&|r| r.selected_final)
        );
    }
    s.push_str("\n## Groups and their specialists (the paper's Table 3)\n\n| arm | seed | group sizes | success per specialist |\n|---|---|---|---|\n");
    for r in results {
        let sizes: Vec<String> = r.summary.group_sizes.iter().map(|x| x.to_string()).collect();
        let succ: Vec<String> =
            r.summary.specialist_success.iter().map(|x| format!("{:.1}", 100.0 * x)).collect();
        let _ = writeln!(s, "| {} | {} | {} | {} |", r.arm, r.seed, sizes.join(", "), succ.join(", "));
    }
    s
}
