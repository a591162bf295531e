//! `gsl experiment`: the paper's comparison of task partitions (its Tables 2 and 3) with the
//! controls it lacks, as a paired design. Every seed has its own generalist, evaluation and
//! selection (`seeds/seed-<s>/shared/`); every arm of that seed is a run of its own
//! (`seeds/seed-<s>/arms/<arm>/`) that starts from copies of those two phases, so within a seed
//! the arms differ only in what they do with the selected variations. Each finished generalist
//! and arm writes a small result file under `results/` (the part worth committing); the tables
//! are built from those files alone, so an experiment spread over several sessions can be
//! assembled from committed copies (`gsl experiment --tables-from DIR`).

use super::config::{Arm, ExecutorKind, GroupsFrom, RunConfig, Scope, Selection};
use super::layout::{self, Phase, PARTITION_FILE, RESULT_FILE, TABLE_FILE};
use super::progress::Progress;
use super::stats::{bootstrap, paired, pearson, spearman, Cell, Interval, Statistic, RESAMPLES};
use super::{read_checked, EvalTable, PartitionRecord, Run, SpecialistRecord, SuccessStats, DONE_FILE};
use crate::features::Encoder;
use crate::fsio::{read_json, write_atomic, write_json};
use crate::training::VariationEval;
use anyhow::{bail, Context, Result};
use gsl_partition::Method;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Results folder of an experiment directory (what `--tables-from` reads).
pub use super::layout::RESULTS_DIR;
use super::layout::{
    experiment_arms_dir, experiment_record as record_path, experiment_shared_dir, is_experiment_record,
    GENERALIST_RECORDS as GENERALIST_DIR, WALL_SECONDS_FILE,
};
/// The generalists' records inside it.
/// Suffix of the phase-2 control arm (the same fine-tune with the demo term off).
pub const CONTROL_SUFFIX: &str = ".ppo-finetune";

/// Success in both evaluation modes (same episode seeds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Modes {
    pub deterministic: f64,
    pub stochastic: f64,
}

impl Modes {
    fn of(r: &VariationEval) -> Modes {
        Modes {
            deterministic: r.deterministic.map_or(r.success_rate, |m| m.success_rate),
            stochastic: r.stochastic.map_or(r.success_rate, |m| m.success_rate),
        }
    }
    fn get(&self, deterministic: bool) -> f64 {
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
    pub arm: String,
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
    fn mean(&self, f: impl Fn(&FaucetScore) -> Option<Modes>) -> Option<Modes> {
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
    pub arm: String,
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
    pub arm: String,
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
    pub a: String,
    pub b: String,
    /// "specialists" or "fine-tuned".
    pub stage: String,
    pub deterministic: Option<Interval>,
    pub stochastic: Option<Interval>,
    /// The paper's value (one seed, no interval), in success-rate units.
    pub paper: Option<f64>,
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

/// Copies a finished phase of another run into a run: into a temporary folder, renamed when
/// complete, so a kill mid-copy leaves no half phase behind.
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

/// Runs `f`, adding its wall time to the total kept in `dir/wall-seconds`; returns the total.
fn timed<T>(dir: &Path, f: impl FnOnce() -> Result<T>) -> Result<(T, f64)> {
    let file = dir.join(WALL_SECONDS_FILE);
    let before: f64 = std::fs::read_to_string(&file).ok().and_then(|s| s.trim().parse().ok()).unwrap_or(0.0);
    let t0 = std::time::Instant::now();
    let out = f();
    let total = before + t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir)?;
    write_atomic(&file, format!("{total:.1}\n").as_bytes())?;
    Ok((out?, total))
}

/// The config of one arm: the seed's config with the arm's grouping.
fn arm_config(shared: &RunConfig, arm: Arm, control: bool, finetune: bool) -> RunConfig {
    let mut c = shared.clone();
    c.partition.k = arm.k();
    match arm {
        Arm::Partition { method, .. } => c.partition.method = method,
        Arm::ShapeHist { .. } => {
            c.partition.method = Method::BalancedGreedy;
            c.partition.encoder = Encoder::ShapeHist;
        }
        Arm::Oracle { .. } => c.partition.groups = GroupsFrom::Families,
        Arm::Continued { .. } => {}
    }
    if control {
        c.finetune.dapg.lambda0 = 0.0;
    }
    if !finetune {
        c.experiment.finetune = false;
    }
    c
}

/// Seed 0's generalist and evaluation taken from a finished `gsl run` directory `from` instead of
/// trained again. The run's config must train and evaluate the same generalist as the
/// experiment's first seed (`RunConfig::same_generalist`); what follows the evaluation may
/// differ. With no config requested, the run's own is the experiment's (or, on a resume, the
/// experiment's saved one). Returns the config to open seed 0 with. Nothing is written before
/// every check has passed; a kill mid-copy leaves no half phase (`copy_phase`), and giving the
/// same run again is a no-op.
fn adopt_generalist(from: &Path, shared: &Path, requested: Option<RunConfig>) -> Result<RunConfig> {
    let read_config = |run: &Path| -> Result<RunConfig> {
        let path = run.join(super::CONFIG_FILE);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!("{}: not a gsl run directory (cannot read {})", run.display(), path.display())
        })?;
        RunConfig::parse_saved(&text).with_context(|| path.display().to_string())
    };
    let theirs = read_config(from).context("--generalist-from")?;
    for ph in [Phase::Generalist, Phase::Eval] {
        if !layout::is_done(from, ph) {
            bail!(
                "--generalist-from {}: its {} phase is not finished (finish it with `gsl run --run-dir {}`)",
                from.display(),
                ph.name(),
                from.display()
            );
        }
    }
    let saved = shared.join(super::CONFIG_FILE);
    let wanted = match requested {
        Some(r) => r,
        None if saved.exists() => read_config(shared)?,
        None => theirs.clone(),
    };
    if !wanted.same_generalist(&theirs) {
        bail!(
            "--generalist-from {}: that run trains or evaluates its generalist with another config than this experiment's first seed (the seed, [suite], [task], [ppo], [generalist] and [eval] must be the same; see {})",
            from.display(),
            from.join(super::CONFIG_FILE).display()
        );
    }
    let checkpoint = |run: &Path| {
        std::fs::read(layout::phase_dir(run, Phase::Generalist).join(gsl_rl::checkpoint::TENSORS_FILE)).ok()
    };
    if layout::is_done(shared, Phase::Generalist) {
        if checkpoint(shared) != checkpoint(from) {
            bail!(
                "--generalist-from {}: this experiment's first seed already has another generalist ({}); the flag applies to a new experiment",
                from.display(),
                shared.display()
            );
        }
    } else if layout::phase_dir(shared, Phase::Generalist).exists() {
        // (A copy in progress lives in a sibling folder until complete, so this is training.)
        bail!(
            "--generalist-from {}: this experiment's first seed has begun training its own generalist ({}); the flag applies to a new experiment",
            from.display(),
            shared.display()
        );
    }
    if !saved.exists() {
        // Seed 0's own run directory, made as `Run::open` makes one, then the two phases.
        Run::open(shared, Some(wanted.clone()), Progress::new(true))?;
    }
    std::fs::create_dir_all(layout::phases_dir(shared))
        .with_context(|| format!("cannot create {}", shared.display()))?;
    for ph in [Phase::Generalist, Phase::Eval] {
        copy_phase(&layout::phase_dir(from, ph), &layout::phase_dir(shared, ph))?;
    }
    Ok(wanted)
}

pub fn run_experiment(
    dir: &Path,
    requested: Option<RunConfig>,
    generalist_from: Option<&Path>,
    progress: Progress,
    jobs: Option<usize>,
    executor: Option<ExecutorKind>,
) -> Result<(ExperimentResults, String)> {
    if dir.join(super::layout::LEGACY_EXPERIMENT_SHARED).join(super::CONFIG_FILE).exists() {
        bail!(
            "{}: an experiment made by an older gsl (one generalist shared by every seed); the protocol now trains one generalist per seed — start a new --run-dir",
            dir.display()
        );
    }
    let requested = match generalist_from {
        Some(from) => Some(adopt_generalist(from, &experiment_shared_dir(dir, 0), requested)?),
        None => requested,
    };
    let overrides = |run: &mut Run| {
        if let Some(j) = jobs {
            run.cfg.executor.jobs = j;
        }
        if let Some(e) = executor {
            run.cfg.executor.kind = e;
        }
    };
    let requested_arms = requested.as_ref().map(|r| r.experiment.clone());
    let mut first = Run::open(&experiment_shared_dir(dir, 0), requested, progress.clone())?;
    overrides(&mut first);
    let mut base = first.cfg.clone();
    let results = dir.join(RESULTS_DIR);
    std::fs::create_dir_all(&results)?;
    // Records restored from a committed copy must come from the same experiment: the same run
    // config in everything but the arm lists and the executor.
    let saved = results.join(super::CONFIG_FILE);
    let theirs = match std::fs::read_to_string(&saved) {
        Ok(text) => Some(RunConfig::parse_saved(&text).with_context(|| saved.display().to_string())?),
        Err(_) => None,
    };
    if let Some(theirs) = &theirs {
        if !theirs.same_run(&base) {
            bail!(
                "{} holds the records of another config (see {}); move them away or pick a new --run-dir",
                results.display(),
                saved.display()
            );
        }
    }
    // The arm lists belong to the experiment, not to a seed's run (whose saved config keeps the
    // lists it started with): the config given now, else the experiment's own latest one.
    base.experiment = requested_arms.or(theirs.map(|t| t.experiment)).unwrap_or(base.experiment);
    base.validate()?;
    let arms = base.arms()?;
    write_atomic(&saved, base.to_toml().as_bytes())?;
    let e = &base.experiment;
    progress.say(&format!(
        "experiment: {} arms ({} for {} seeds, {} for the first), one generalist per seed",
        arms.len(),
        e.arms.len(),
        e.seeds,
        e.one_seed_arms.len()
    ));
    let max_seeds = arms.iter().map(|(_, n)| *n).max().unwrap_or(1) as u64;
    let listed = |names: &[String], arm: Arm| names.iter().any(|n| n.parse::<Arm>().ok() == Some(arm));
    // The arms of every seed, seed by seed, first (the headline comparison complete before the
    // rest), then the first seed's own arms.
    let mut order: Vec<(u64, Arm)> = Vec::new();
    for s in 0..max_seeds {
        order.extend(arms.iter().filter(|(_, n)| *n > 1 || max_seeds == 1).map(|(a, _)| (s, *a)));
    }
    if max_seeds > 1 {
        order.extend(arms.iter().filter(|(_, n)| *n == 1).map(|(a, _)| (0, *a)));
    }
    let mut shared_runs: Vec<Option<Run>> = (0..max_seeds).map(|_| None).collect();
    shared_runs[0] = Some(first);
    for (s, arm) in order {
        let finetune = e.finetune && (s as usize) < e.finetune_seeds && listed(&e.finetune_arms, arm);
        let control = finetune && listed(&e.finetune_control, arm);
        let todo: Vec<bool> = [false, true]
            .into_iter()
            .filter(|&c| !c || control)
            .filter(|&c| !record_path(&results, &arm_name(arm, c), s).exists())
            .collect();
        if todo.is_empty() {
            continue;
        }
        if shared_runs[s as usize].is_none() {
            let mut cfg = base.clone();
            cfg.seed = base.seed + s;
            let mut run = Run::open(&experiment_shared_dir(dir, s), Some(cfg), progress.clone())?;
            overrides(&mut run);
            shared_runs[s as usize] = Some(run);
        }
        let shared = shared_runs[s as usize].as_ref().expect("opened above");
        shared_phases(shared, s, &results, &progress)?;
        for c in todo {
            run_arm(dir, shared, arm, s, c, finetune, &results, &progress)?;
        }
    }
    write_tables(&results, dir)
}

/// The seed's generalist and evaluation, and their record.
fn shared_phases(shared: &Run, s: u64, results: &Path, progress: &Progress) -> Result<()> {
    let path = record_path(results, GENERALIST_DIR, s);
    if path.exists() && shared.is_done(Phase::Eval) {
        return Ok(());
    }
    progress.say(&format!("experiment: seed {s}: generalist and evaluation"));
    let (table, wall_s) = timed(&shared.dir, || {
        shared.generalist()?;
        shared.eval()
    })?;
    let det = table.stats_deterministic.unwrap_or(table.stats);
    let sto = table.stats_stochastic.unwrap_or(table.stats);
    let rec = GeneralistRecord {
        seed: s,
        root_seed: shared.cfg.seed,
        steps: trained_steps(&shared.phase_dir(Phase::Generalist))?,
        deterministic: det,
        stochastic: sto,
        under_half_stochastic: table.rows.iter().filter(|r| Modes::of(r).stochastic < 0.5).count(),
        selected: shared.select(&table).iter().map(|&v| shared.suite.variations[v].id.clone()).collect(),
        wall_s,
    };
    std::fs::create_dir_all(path.parent().expect("has a parent"))?;
    write_json(&path, &rec)
}

/// Steps a finished training phase ran (its metrics' last row).
fn trained_steps(phase: &Path) -> Result<u64> {
    let path = phase.join(crate::training::METRICS_FILE);
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(crate::training::metrics_rows(&text)
        .iter()
        .filter_map(|(_, r)| r.as_ref().map(|r| r.steps))
        .next_back()
        .unwrap_or(0))
}

/// An arm's folder and record name: the arm, or for its phase-2 control the arm + suffix.
fn arm_name(arm: Arm, control: bool) -> String {
    format!("{arm}{}", if control { CONTROL_SUFFIX } else { "" })
}

#[allow(clippy::too_many_arguments)]
fn run_arm(
    dir: &Path,
    shared: &Run,
    arm: Arm,
    s: u64,
    control: bool,
    finetune: bool,
    results: &Path,
    progress: &Progress,
) -> Result<()> {
    let name = arm_name(arm, control);
    let path = record_path(results, &name, s);
    progress.say(&format!("experiment: {name}, seed {s}"));
    let arms_dir = experiment_arms_dir(dir, s);
    let arm_dir = arms_dir.join(&name);
    let cfg = arm_config(&shared.cfg, arm, control, finetune);
    // The arm's run directory first (its config and marker), then the phases it starts from:
    // the seed's generalist and evaluation, or for the control everything of its arm before
    // phase 2.
    let run = Run::open(&arm_dir, Some(cfg), progress.clone())?;
    std::fs::create_dir_all(layout::phases_dir(&arm_dir))?;
    let from = layout::phases_dir(&arms_dir.join(arm.to_string()));
    if control && from.is_dir() {
        for e in std::fs::read_dir(&from).with_context(|| format!("cannot read {}", from.display()))? {
            let e = e?;
            let phase = Phase::parse(&e.file_name().to_string_lossy());
            if let Some(ph) = phase.filter(|p| !matches!(p, Phase::Finetune | Phase::FinalEval)) {
                if e.file_type()?.is_dir() {
                    copy_phase(&e.path(), &layout::phase_dir(&arm_dir, ph))?;
                }
            }
        }
    } else {
        if control {
            // The arm's record was restored from a committed copy and its run directory is
            // gone: the control trains the arm's phases before phase 2 itself. Its config
            // differs from the arm's in the demo term's weight only, so they come out the same.
            progress.say(&format!(
                "experiment: {name}, seed {s}: {} is gone, its phases before phase 2 train again",
                from.display()
            ));
        }
        for ph in [Phase::Generalist, Phase::Eval] {
            copy_phase(&shared.phase_dir(ph), &layout::phase_dir(&arm_dir, ph))?;
        }
    }
    let steps_each = run.cfg.specialist.steps;
    let (_, wall_s) = timed(&arm_dir, || match arm {
        Arm::Continued { scope, k } => {
            run.execute_continued(scope == Scope::All, k as u64 * steps_each, finetune).map(|_| ())
        }
        _ => run.execute_with(finetune).map(|_| ()),
    })?;
    let rec = arm_record(&run, &name, arm, s, wall_s, finetune)?;
    std::fs::create_dir_all(path.parent().expect("has a parent"))?;
    write_json(&path, &rec)
}

/// The arm's record from its finished run directory.
fn arm_record(run: &Run, name: &str, arm: Arm, s: u64, wall_s: f64, finetune: bool) -> Result<ArmRecord> {
    let n = run.suite.len();
    let eval: EvalTable =
        read_checked(&run.phase_dir(Phase::Eval).join(TABLE_FILE), |t: &EvalTable| t.check(Some(n)))?;
    let finetuned: Option<EvalTable> = if finetune {
        Some(read_checked(&run.phase_dir(Phase::FinalEval).join(TABLE_FILE), |t: &EvalTable| {
            t.check(Some(n))
        })?)
    } else {
        None
    };
    let (specialists, grouping): (Vec<SpecialistRecord>, String) = match arm {
        Arm::Continued { scope, k } => (
            vec![read_json(&run.phase_dir(Phase::Continued).join(RESULT_FILE))?],
            format!(
                "none: the generalist trains on for {k} x {} steps on {} variations",
                run.cfg.specialist.steps,
                if scope == Scope::All { "all" } else { "the selected" }
            ),
        ),
        _ => {
            let part: PartitionRecord = read_json(&run.phase_dir(Phase::Partition).join(PARTITION_FILE))?;
            let recs = (0..part.groups.len())
                .map(|i| read_json(&run.phase_dir(Phase::Specialist(i)).join(RESULT_FILE)))
                .collect::<Result<Vec<SpecialistRecord>>>()?;
            let how = if part.method == "oracle" {
                "the generator's families".to_string()
            } else {
                part.features.clone()
            };
            (recs, format!("{} on {how}", part.method))
        }
    };
    let row = |t: &EvalTable, v: usize| t.rows.iter().find(|r| r.variation == v).map(Modes::of);
    let mut faucets = Vec::new();
    let mut specialist_success = Vec::new();
    for (g, rec) in specialists.iter().enumerate() {
        let rows: Vec<Modes> = rec.eval.iter().map(Modes::of).collect();
        let m = rows.len().max(1) as f64;
        specialist_success.push(Modes {
            deterministic: rows.iter().map(|r| r.deterministic).sum::<f64>() / m,
            stochastic: rows.iter().map(|r| r.stochastic).sum::<f64>() / m,
        });
        for r in &rec.eval {
            let var = &run.suite.variations[r.variation];
            faucets.push(FaucetScore {
                id: var.id.clone(),
                family: var.info.as_ref().map(|i| i.family.name().to_string()),
                group: g,
                generalist: row(&eval, r.variation).context("the evaluation lacks a selected variation")?,
                specialist: Modes::of(r),
                finetuned: finetuned.as_ref().and_then(|t| row(t, r.variation)),
            });
        }
    }
    faucets.sort_by(|a, b| a.id.cmp(&b.id));
    let finetuned_all = finetuned.as_ref().map(|t| Modes {
        deterministic: t.stats_deterministic.unwrap_or(t.stats).mean,
        stochastic: t.stats_stochastic.unwrap_or(t.stats).mean,
    });
    let steps_each = match arm {
        Arm::Continued { k, .. } => k as u64 * run.cfg.specialist.steps,
        _ => run.cfg.specialist.steps,
    };
    Ok(ArmRecord {
        arm: name.to_string(),
        seed: s,
        root_seed: run.cfg.seed,
        grouping,
        group_sizes: specialists.iter().map(|r| r.variations.len()).collect(),
        specialist_success,
        faucets,
        steps_each,
        steps_total: steps_each * specialists.len() as u64,
        finetune_steps: finetune.then_some(run.cfg.finetune.steps),
        finetuned_all,
        wall_s,
    })
}

/// Every record under a results folder: its config, the generalists and the arms.
pub fn read_results(results: &Path) -> Result<(RunConfig, Vec<GeneralistRecord>, Vec<ArmRecord>)> {
    let cfg_path = results.join(super::CONFIG_FILE);
    let text = std::fs::read_to_string(&cfg_path).with_context(|| {
        format!("{}: not an experiment's results folder (no {})", results.display(), super::CONFIG_FILE)
    })?;
    let cfg = RunConfig::parse_saved(&text).with_context(|| cfg_path.display().to_string())?;
    let mut gens = Vec::new();
    let mut arms = Vec::new();
    let mut folders: Vec<PathBuf> = std::fs::read_dir(results)?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
        .map(|e| e.path())
        .collect();
    folders.sort();
    for f in folders {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&f)?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| {
                let n = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
                is_experiment_record(&n)
            })
            .collect();
        files.sort();
        for p in files {
            if f.file_name().is_some_and(|n| n == GENERALIST_DIR) {
                gens.push(read_json::<GeneralistRecord>(&p)?);
            } else {
                arms.push(read_json::<ArmRecord>(&p)?);
            }
        }
    }
    gens.sort_by_key(|g| g.seed);
    Ok((cfg, gens, arms))
}

/// Builds `experiment.json` and `experiment.md` in `out` from the records under `results`
/// (the picture is the report's: `report::plots::experiment_plot`).
pub fn write_tables(results: &Path, out: &Path) -> Result<(ExperimentResults, String)> {
    let (cfg, gens, records) = read_results(results)?;
    let res = summarise(&cfg, gens, records);
    let md = markdown(&cfg, &res);
    write_json(&out.join("experiment.json"), &res)?;
    write_atomic(&out.join("experiment.md"), md.as_bytes())?;
    Ok((res, md))
}

/// The cells of one arm: (seed, faucet) scores at one stage and mode.
fn cells(records: &[&ArmRecord], stage: Stage, deterministic: bool) -> Vec<Cell> {
    records
        .iter()
        .flat_map(|r| {
            r.faucets.iter().filter_map(move |f| {
                let m = match stage {
                    Stage::Generalist => Some(f.generalist),
                    Stage::Specialists => Some(f.specialist),
                    Stage::Finetuned => f.finetuned,
                }?;
                Some(Cell { faucet: f.id.clone(), seed: r.seed, value: m.get(deterministic) })
            })
        })
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    Generalist,
    Specialists,
    Finetuned,
}

/// The interval seed of a named estimate, so rebuilding the tables gives the same numbers. An
/// arm's intervals are seeded by stage, mode and statistic only (common random numbers across
/// arms: the same cells give the same interval); a difference by its name.
fn interval_seed(name: &str) -> u64 {
    gsl_seed::stream(0x5EED, name)
}

fn interval(c: &[Cell], stat: Statistic, name: &str) -> Option<Interval> {
    (!c.is_empty()).then(|| bootstrap(c, stat, RESAMPLES, interval_seed(name)))
}

/// The arms in the order the config lists them, then any others found.
fn arm_names(cfg: &RunConfig, records: &[ArmRecord]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    let e = &cfg.experiment;
    for a in e.arms.iter().chain(&e.one_seed_arms) {
        names.push(a.clone());
        if e.finetune_control.contains(a) {
            names.push(format!("{a}{CONTROL_SUFFIX}"));
        }
    }
    for r in records {
        if !names.contains(&r.arm) {
            names.push(r.arm.clone());
        }
    }
    names.retain(|n| records.iter().any(|r| &r.arm == n));
    names
}

pub fn summarise(
    cfg: &RunConfig,
    generalists: Vec<GeneralistRecord>,
    mut records: Vec<ArmRecord>,
) -> ExperimentResults {
    let order = arm_names(cfg, &records);
    records.sort_by_key(|r| (order.iter().position(|n| *n == r.arm), r.seed));
    let of = |name: &str| records.iter().filter(|r| r.arm == name).collect::<Vec<_>>();
    let mut arms = Vec::new();
    for name in arm_names(cfg, &records) {
        let rs = of(&name);
        let iv =
            |stage, det, stat| interval(&cells(&rs, stage, det), stat, &format!("{stage:?}/{det}/{stat:?}"));
        arms.push(ArmSummary {
            arm: name.clone(),
            seeds: rs.len(),
            steps_total: rs.first().map_or(0, |r| r.steps_total),
            generalist: iv(Stage::Generalist, true, Statistic::Mean),
            specialists_deterministic: iv(Stage::Specialists, true, Statistic::Mean),
            specialists_deterministic_iqm: iv(Stage::Specialists, true, Statistic::Iqm),
            specialists_stochastic: iv(Stage::Specialists, false, Statistic::Mean),
            specialists_stochastic_iqm: iv(Stage::Specialists, false, Statistic::Iqm),
            finetuned_deterministic: iv(Stage::Finetuned, true, Statistic::Mean),
            finetuned_stochastic: iv(Stage::Finetuned, false, Statistic::Mean),
            wall_s: rs.iter().map(|r| r.wall_s).sum(),
        });
    }
    // The comparisons the issue asks for, at the config's k; the paper's Table 2 beside them.
    let k = cfg.partition.k;
    let (pcd, rnd, rnd2) =
        (format!("balanced-greedy-{k}"), format!("random-{k}"), format!("random-{}", 2 * k));
    let paper = |v: f64| (k == 4).then_some(v);
    // Against each continued generalist, the best GSL arm of its budget (kb specialists, the
    // same kb × specialist steps): the arm a user would pick, chosen among the arms run on every
    // seed the continued arm was (so an arm of easier seeds only cannot win), by its mean on
    // those cells.
    let best_against = |continued: &str, kb: usize| -> Option<String> {
        let c = cells(&of(continued), Stage::Specialists, true);
        if c.is_empty() {
            return None;
        }
        let seeds: std::collections::BTreeSet<u64> = c.iter().map(|x| x.seed).collect();
        arms.iter()
            .filter(|a| {
                a.arm.parse::<Arm>().is_ok_and(|arm| !matches!(arm, Arm::Continued { .. }) && arm.k() == kb)
            })
            .filter_map(|a| {
                let mine: Vec<Cell> = cells(&of(&a.arm), Stage::Specialists, true)
                    .into_iter()
                    .filter(|x| seeds.contains(&x.seed))
                    .collect();
                let covered: std::collections::BTreeSet<u64> = mine.iter().map(|x| x.seed).collect();
                (covered == seeds)
                    .then(|| (a.arm.clone(), mine.iter().map(|x| x.value).sum::<f64>() / mine.len() as f64))
            })
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(n, _)| n)
    };
    let mut pairs: Vec<(String, String, String, Stage, Option<f64>)> = vec![
        (format!("PCD-{k} − random-{k}"), pcd.clone(), rnd.clone(), Stage::Specialists, paper(0.827 - 0.756)),
        (
            format!("PCD-{k} − random-{}", 2 * k),
            pcd.clone(),
            rnd2.clone(),
            Stage::Specialists,
            paper(0.827 - 0.834),
        ),
        (
            format!("random-{} − random-{k}", 2 * k),
            rnd2.clone(),
            rnd.clone(),
            Stage::Specialists,
            paper(0.834 - 0.756),
        ),
        (
            "balanced − vanilla k-means".into(),
            pcd.clone(),
            format!("kmeans-{k}"),
            Stage::Specialists,
            paper(0.827 - 0.758),
        ),
        (
            "balanced-optimal − balanced-greedy".into(),
            format!("balanced-optimal-{k}"),
            pcd.clone(),
            Stage::Specialists,
            None,
        ),
        (format!("oracle-{k} − random-{k}"), format!("oracle-{k}"), rnd.clone(), Stage::Specialists, None),
        (
            format!("PCD-{k} − shape-hist-{k}"),
            pcd.clone(),
            format!("shape-hist-{k}"),
            Stage::Specialists,
            None,
        ),
    ];
    // The paper's method against the rival explanation (more samples, no specialists).
    pairs.push((
        format!("PCD-{k} − continued-selected-{k}"),
        pcd.clone(),
        format!("continued-selected-{k}"),
        Stage::Specialists,
        None,
    ));
    for c in &arms {
        if let Ok(Arm::Continued { k: kb, .. }) = c.arm.parse::<Arm>() {
            if let Some(b) = best_against(&c.arm, kb) {
                pairs.push((
                    format!("best GSL arm ({b}) − {}", c.arm),
                    b,
                    c.arm.clone(),
                    Stage::Specialists,
                    None,
                ));
            }
        }
    }
    pairs.extend([
        (format!("fine-tuned: PCD-{k} − random-{k}"), pcd.clone(), rnd.clone(), Stage::Finetuned, None),
        (format!("fine-tuned: PCD-{k} − random-{}", 2 * k), pcd.clone(), rnd2, Stage::Finetuned, None),
        (
            format!("fine-tuned: PCD-{k} − continued-selected-{k}"),
            pcd.clone(),
            format!("continued-selected-{k}"),
            Stage::Finetuned,
            None,
        ),
    ]);
    for a in &cfg.experiment.finetune_control {
        pairs.push((
            format!("fine-tuned {a}: DAPG − the same steps without demos (λ0 = 0)"),
            a.clone(),
            format!("{a}{CONTROL_SUFFIX}"),
            Stage::Finetuned,
            None,
        ));
    }
    let mut differences = Vec::new();
    for (name, a, b, stage, paper) in pairs {
        let (ra, rb) = (of(&a), of(&b));
        if ra.is_empty() || rb.is_empty() {
            continue;
        }
        let iv = |det: bool| {
            interval(
                &paired(&cells(&ra, stage, det), &cells(&rb, stage, det)),
                Statistic::Mean,
                &format!("{name}/{det}"),
            )
        };
        let (d, st) = (iv(true), iv(false));
        if d.is_none() && st.is_none() {
            continue;
        }
        let stage = if stage == Stage::Finetuned { "fine-tuned" } else { "specialists" }.to_string();
        differences.push(Difference { name, a, b, stage, deterministic: d, stochastic: st, paper });
    }
    let (finetune, finetune_prediction) = phase2(&records);
    ExperimentResults {
        resamples: RESAMPLES,
        generalists,
        arms,
        differences,
        finetune,
        finetune_prediction,
        records,
    }
}

/// Phase 2's rows and the correlation of specialist with fine-tuned success.
fn phase2(records: &[ArmRecord]) -> (Vec<FinetuneRow>, Option<Prediction>) {
    let mut rows = Vec::new();
    let (mut cells, mut means) = (Vec::new(), Vec::new());
    for r in records {
        let (Some(specialists), Some(finetuned)) = (r.mean(|f| Some(f.specialist)), r.mean(|f| f.finetuned))
        else {
            continue;
        };
        rows.push(FinetuneRow {
            arm: r.arm.clone(),
            seed: r.seed,
            specialists,
            finetuned,
            finetuned_all: r.finetuned_all,
        });
        if r.arm.ends_with(CONTROL_SUFFIX) {
            continue;
        }
        means.push((specialists.deterministic, finetuned.deterministic));
        cells.extend(r.faucets.iter().filter_map(|f| {
            Some(((r.seed, f.id.clone()), (f.specialist.deterministic, f.finetuned?.deterministic)))
        }));
    }
    let mut by_faucet: BTreeMap<&(u64, String), Vec<(f64, f64)>> = BTreeMap::new();
    for (key, v) in &cells {
        by_faucet.entry(key).or_default().push(*v);
    }
    let centred: Vec<(f64, f64)> = by_faucet
        .values()
        .filter(|v| v.len() > 1)
        .flat_map(|v| {
            let n = v.len() as f64;
            let (mx, my) = (v.iter().map(|p| p.0).sum::<f64>() / n, v.iter().map(|p| p.1).sum::<f64>() / n);
            v.iter().map(move |&(x, y)| (x - mx, y - my))
        })
        .collect();
    let cells: Vec<(f64, f64)> = cells.into_iter().map(|(_, v)| v).collect();
    let prediction = (means.len() >= 2).then(|| Prediction {
        cells: cells.len(),
        pearson_cells: pearson(&cells),
        pearson_within_faucet: pearson(&centred),
        rows: means.len(),
        spearman_rows: spearman(&means),
    });
    (rows, prediction)
}

/// One markdown table row, newline included.
fn md_row<const N: usize>(cells: [String; N]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

/// "41.2 [35.0, 47.9]" in %.
fn ci(i: &Option<Interval>) -> String {
    match i {
        Some(i) if i.low.is_finite() => format!("{} [{}, {}]", pct(i.estimate), pct(i.low), pct(i.high)),
        Some(i) => pct(i.estimate),
        None => "-".into(),
    }
}

/// Signed, in percentage points.
fn ci_pp(i: &Option<Interval>) -> String {
    match i {
        Some(i) => format!("{:+.1} [{:+.1}, {:+.1}]", 100.0 * i.estimate, 100.0 * i.low, 100.0 * i.high),
        None => "-".into(),
    }
}

pub fn markdown(cfg: &RunConfig, res: &ExperimentResults) -> String {
    let mut s = String::from("# GSL-PCD experiment: task partitions compared, with controls\n\n");
    let e = &cfg.experiment;
    let _ = writeln!(
        s,
        "Task: {} agent, {} observation, {} faucets (suite seed {}). Per seed: one generalist ([generalist] steps {}, plateau window {}), evaluated on {} episodes per faucet in both modes; the faucets {} are selected and every arm of that seed works on the same selection. Specialists get {} steps each; the continued generalist gets k × that. Phase 2: {} demos per faucet, then {} steps of PPO+DAPG (λ0 = {}) for {} on the first {} seed(s); its control ({}) repeats it with λ0 = 0. Seeds: {} for {}; 1 for {}.\n",
        cfg.task.agent.name(),
        cfg.task.obs.name(),
        cfg.suite.size,
        cfg.suite.seed,
        cfg.generalist.steps,
        cfg.generalist.plateau_window,
        cfg.eval.episodes,
        {
            let mode = match cfg.eval.mode {
                crate::training::EvalMode::Deterministic => "mean-action",
                crate::training::EvalMode::Stochastic => "sampled",
            };
            match cfg.partition.selection {
                Selection::BelowMedian => format!("strictly below its median {mode} success"),
                Selection::LowerHalf => format!(
                    "in its lower half by {mode} success (ties broken by the other mode, then suite order)"
                ),
                Selection::All => "— all of them —".to_string(),
            }
        },
        cfg.specialist.steps,
        cfg.demos.per_variation,
        cfg.finetune.steps,
        cfg.finetune.dapg.lambda0,
        if e.finetune { e.finetune_arms.join(", ") } else { "no arm".into() },
        e.finetune_seeds.min(e.seeds),
        if e.finetune_control.is_empty() { "none".to_string() } else { e.finetune_control.join(", ") },
        e.seeds,
        e.arms.join(", "),
        if e.one_seed_arms.is_empty() { "none".to_string() } else { e.one_seed_arms.join(", ") },
    );
    let _ = writeln!(
        s,
        "Intervals: 95% percentile bootstrap, {} resamples, stratified by faucet — faucets drawn with replacement, then that faucet's seeds (runs) with replacement; a cell is one seed's success rate on one faucet, never an episode. IQM: the mean of the middle 50% of the cells. All success rates in %.\n",
        res.resamples
    );
    let _ = writeln!(
        s,
        "Oracle groups: the selected faucets' generator families, {}.\n",
        gsl_partition::classes::REGROUP_RULE
    );
    s.push_str("## The generalists (Table 1, both modes)\n\n| seed | steps | mean action: mean / median / min / max | sampled: mean / median / min / max | faucets under 50% (sampled) | selected | wall time |\n|---|---|---|---|---|---|---|\n");
    for g in &res.generalists {
        let t = |x: &SuccessStats| {
            format!("{} / {} / {} / {}", pct(x.mean), pct(x.median), pct(x.min), pct(x.max))
        };
        s.push_str(&md_row([
            g.seed.to_string(),
            g.steps.to_string(),
            t(&g.deterministic),
            t(&g.stochastic),
            format!("{} of {}", g.under_half_stochastic, g.deterministic.count),
            g.selected.len().to_string(),
            format!("{:.0} s", g.wall_s),
        ]));
    }
    s.push_str("\n## Success on the selected faucets (the paper's Table 2, with intervals)\n\n| arm | seeds | steps (arm total) | generalist | specialists, mean action | IQM | specialists, sampled | IQM | fine-tuned, mean action | fine-tuned, sampled | wall time |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for a in &res.arms {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} s |",
            a.arm,
            a.seeds,
            a.steps_total,
            ci(&a.generalist),
            ci(&a.specialists_deterministic),
            ci(&a.specialists_deterministic_iqm),
            ci(&a.specialists_stochastic),
            ci(&a.specialists_stochastic_iqm),
            ci(&a.finetuned_deterministic),
            ci(&a.finetuned_stochastic),
            a.wall_s
        );
    }
    // Arms of different seed counts are compared within a seed only: each seed's own means.
    let seeds: Vec<u64> = res.generalists.iter().map(|g| g.seed).collect();
    if seeds.len() > 1 {
        let _ = write!(
            s,
            "\nEach seed alone (its generalist and selection differ, so compare arms down a column; mean action / sampled):\n\n| arm |"
        );
        for g in &seeds {
            let _ = write!(s, " seed {g} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(seeds.len()));
        s.push('\n');
        for a in &res.arms {
            let _ = write!(s, "| {} |", a.arm);
            for g in &seeds {
                let cell = res
                    .records
                    .iter()
                    .find(|r| r.arm == a.arm && r.seed == *g)
                    .and_then(|r| r.mean(|f| Some(f.specialist)))
                    .map_or("-".into(), |m| format!("{} / {}", pct(m.deterministic), pct(m.stochastic)));
                let _ = write!(s, " {cell} |");
            }
            s.push('\n');
        }
    }
    s.push_str("\n## Paired differences (same seed, same faucet), percentage points\n\n| comparison | cells | mean action | sampled | the paper (1 seed, mean action) |\n|---|---|---|---|---|\n");
    for d in &res.differences {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            d.name,
            d.deterministic.or(d.stochastic).map_or(0, |i| i.cells),
            ci_pp(&d.deterministic),
            ci_pp(&d.stochastic),
            d.paper.map_or("-".into(), |p| format!("{:+.1}", 100.0 * p))
        );
    }
    s.push_str("\n\"Best GSL arm\" is picked after the fact — of the arms with as many specialists as the continued arm's k and run on every seed it was, the one with the largest mean-action mean on those seeds —, so its difference is optimistic.\n");
    if !res.finetune.is_empty() {
        s.push_str("\n## Phase 2: specialists and the fine-tuned generalist\n\n| arm | seed | specialists on the selected faucets, mean action / sampled | fine-tuned there | fine-tuned on every faucet |\n|---|---|---|---|---|\n");
        let both = |m: &Modes| format!("{} / {}", pct(m.deterministic), pct(m.stochastic));
        for r in &res.finetune {
            s.push_str(&md_row([
                r.arm.clone(),
                r.seed.to_string(),
                both(&r.specialists),
                both(&r.finetuned),
                r.finetuned_all.as_ref().map_or("-".into(), both),
            ]));
        }
        if let Some(p) = &res.finetune_prediction {
            let _ = writeln!(
                s,
                "\nDoes specialist success predict fine-tune success (DAPG fine-tunes, mean action)? Pearson r over {} (arm, seed, faucet) cells: {:.2} (much of it how easy each faucet is); {:.2} within faucets (each cell less its faucet's mean over the arms); Spearman ρ over the {} arms' means: {:.2}. Descriptive, no interval: the arms share their seed's generalist and selection.",
                p.cells, p.pearson_cells, p.pearson_within_faucet, p.rows, p.spearman_rows
            );
        }
    }
    s.push_str("\n## Groups and their specialists (the paper's Table 3)\n\n| arm | seed | grouping | group sizes | success per specialist, mean action | sampled |\n|---|---|---|---|---|---|\n");
    for r in &res.records {
        let join = |f: &dyn Fn(&Modes) -> f64| {
            r.specialist_success.iter().map(|m| pct(f(m))).collect::<Vec<_>>().join(", ")
        };
        let sizes: Vec<String> = r.group_sizes.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            r.arm,
            r.seed,
            r.grouping,
            sizes.join(", "),
            join(&|m| m.deterministic),
            join(&|m| m.stochastic)
        );
    }
    // Per faucet: the mean over the seeds that selected it, for the arms of every seed.
    let headline: Vec<&String> = e.arms.iter().filter(|a| res.records.iter().any(|r| &r.arm == *a)).collect();
    let mut ids: Vec<(String, Option<String>)> =
        res.records.iter().flat_map(|r| r.faucets.iter().map(|f| (f.id.clone(), f.family.clone()))).collect();
    ids.sort();
    ids.dedup();
    let _ = write!(s, "\n## Per faucet (mean action; mean over the seeds that selected it)\n\n| faucet | family | selected in seeds | generalist |");
    for a in &headline {
        let _ = write!(s, " {a} |");
    }
    s.push_str("\n|---|---|---|---|");
    s.push_str(&"---|".repeat(headline.len()));
    s.push('\n');
    for (id, family) in &ids {
        let mean_of = |arm: &str, f: &dyn Fn(&FaucetScore) -> f64| -> Option<f64> {
            let v: Vec<f64> = res
                .records
                .iter()
                .filter(|r| r.arm == arm)
                .flat_map(|r| r.faucets.iter().filter(|x| &x.id == id).map(f))
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let seeds = res.generalists.iter().filter(|g| g.selected.contains(id)).count();
        let gen = headline.first().and_then(|a| mean_of(a, &|x| x.generalist.deterministic));
        let _ = write!(
            s,
            "| {id} | {} | {seeds} | {} |",
            family.as_deref().unwrap_or("-"),
            gen.map_or("-".into(), pct)
        );
        for a in &headline {
            let _ = write!(s, " {} |", mean_of(a, &|x| x.specialist.deterministic).map_or("-".into(), pct));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One seed's record of `arm` with the given mean-action success per faucet.
    fn record(arm: &str, k: usize, success: &[f64]) -> ArmRecord {
        let modes = |v: f64| Modes { deterministic: v, stochastic: v };
        ArmRecord {
            arm: arm.into(),
            seed: 0,
            root_seed: 0,
            grouping: "test".into(),
            group_sizes: vec![success.len()],
            specialist_success: vec![modes(0.0)],
            faucets: success
                .iter()
                .enumerate()
                .map(|(i, &v)| FaucetScore {
                    id: format!("faucet-{i:04}"),
                    family: None,
                    group: 0,
                    generalist: modes(0.0),
                    specialist: modes(v),
                    finetuned: None,
                })
                .collect(),
            steps_each: 100,
            steps_total: 100 * k as u64,
            finetune_steps: None,
            finetuned_all: None,
            wall_s: 0.0,
        }
    }

    #[test]
    fn each_continued_generalist_meets_the_best_arm_of_its_own_budget() {
        let mut cfg = RunConfig::default();
        cfg.partition.k = 4;
        let seed = |mut r: ArmRecord, s: u64| {
            r.seed = s;
            r
        };
        let records = vec![
            record("random-4", 4, &[0.2, 0.4]),
            seed(record("random-4", 4, &[0.2, 0.4]), 1),
            record("balanced-greedy-4", 4, &[0.1, 0.1]),
            seed(record("balanced-greedy-4", 4, &[0.1, 0.1]), 1),
            // Best of all on seed 0, but never run on seed 1: it cannot stand for GSL against
            // a continued generalist of both seeds.
            record("shape-hist-4", 4, &[0.9, 0.9]),
            record("random-8", 8, &[0.6, 0.8]),
            record("continued-selected-4", 4, &[0.3, 0.3]),
            seed(record("continued-selected-4", 4, &[0.3, 0.3]), 1),
            record("continued-selected-8", 8, &[0.5, 0.5]),
            record("continued-all-4", 4, &[0.5, 0.5]),
        ];
        let results = summarise(&cfg, Vec::new(), records);
        let diff = |name: &str| {
            results.differences.iter().find(|d| d.name == name).unwrap_or_else(|| {
                panic!("no '{name}' in {:?}", results.differences.iter().map(|d| &d.name).collect::<Vec<_>>())
            })
        };
        // random-8's 800 steps against the continued generalist's 800, not its 400.
        let at8 = diff("best GSL arm (random-8) − continued-selected-8");
        assert!((at8.deterministic.unwrap().estimate - 0.2).abs() < 1e-9);
        let at4 = diff("best GSL arm (random-4) − continued-selected-4");
        assert!((at4.deterministic.unwrap().estimate - 0.0).abs() < 1e-9);
        assert_eq!(at4.deterministic.unwrap().cells, 4);
        // A continued arm of seed 0 alone meets the best arm of seed 0.
        let all = diff("best GSL arm (shape-hist-4) − continued-all-4");
        assert!((all.deterministic.unwrap().estimate - 0.4).abs() < 1e-9);
        assert!(!results
            .differences
            .iter()
            .any(|d| d.name == "best GSL arm (random-8) − continued-selected-4"));
    }

    #[test]
    fn phase_two_correlates_the_dapg_fine_tunes_and_leaves_the_control_out() {
        let tuned = |arm: &str, spec: &[f64], fine: &[f64]| {
            let mut r = record(arm, 4, spec);
            for (f, &v) in r.faucets.iter_mut().zip(fine) {
                f.finetuned = Some(Modes { deterministic: v, stochastic: v });
            }
            r
        };
        // Within each faucet the better specialist fine-tunes better; the control (no demos)
        // would break that if it were counted.
        let records = vec![
            tuned("random-4", &[0.1, 0.5], &[0.0, 0.4]),
            tuned("balanced-greedy-4", &[0.3, 0.7], &[0.2, 0.6]),
            tuned("balanced-greedy-4.ppo-finetune", &[0.3, 0.7], &[0.9, 0.0]),
            record("random-8", 8, &[0.9, 0.9]),
        ];
        let (rows, p) = phase2(&records);
        assert_eq!(
            rows.iter().map(|r| r.arm.as_str()).collect::<Vec<_>>(),
            ["random-4", "balanced-greedy-4", "balanced-greedy-4.ppo-finetune"]
        );
        let p = p.unwrap();
        assert_eq!((p.cells, p.rows), (4, 2));
        assert!((p.pearson_within_faucet - 1.0).abs() < 1e-9, "{p:?}");
        assert!((p.spearman_rows - 1.0).abs() < 1e-9);
    }
}
