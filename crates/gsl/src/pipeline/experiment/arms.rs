//! Running the experiment: each seed's shared generalist, each arm from copies of its phases,
//! and the records they leave.

use super::records::*;
use super::summary::write_tables;
use crate::features::Encoder;
use crate::fsio::{read_json, write_atomic, write_json};
use crate::pipeline::config::{Arm, ArmRun, ExecutorKind, GroupsFrom, RunConfig, Scope};
use crate::pipeline::layout::DONE_FILE;
use crate::pipeline::layout::{self, Phase, RESULT_FILE, TABLE_FILE};
use crate::pipeline::layout::{
    experiment_arms_dir, experiment_record, experiment_shared_dir, GENERALIST_RECORDS, METRICS_FILE,
    RESULTS_DIR, WALL_SECONDS_FILE,
};
use crate::pipeline::progress::Progress;
use crate::pipeline::records::read_checked;
use crate::pipeline::{EvalTable, Run, SpecialistRecord};
use anyhow::{bail, Context, Result};
use gsl_partition::Method;
use std::path::Path;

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
        let path = run.join(crate::pipeline::layout::CONFIG_FILE);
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
    let saved = shared.join(crate::pipeline::layout::CONFIG_FILE);
    let wanted = match requested {
        Some(r) => r,
        None if saved.exists() => read_config(shared)?,
        None => theirs.clone(),
    };
    if !wanted.same_generalist(&theirs) {
        bail!(
            "--generalist-from {}: that run trains or evaluates its generalist with another config than this experiment's first seed (the seed, [suite], [task], [ppo], [generalist] and [eval] must be the same; see {})",
            from.display(),
            from.join(crate::pipeline::layout::CONFIG_FILE).display()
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
    if dir
        .join(crate::pipeline::layout::LEGACY_EXPERIMENT_SHARED)
        .join(crate::pipeline::layout::CONFIG_FILE)
        .exists()
    {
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
    let saved = results.join(crate::pipeline::layout::CONFIG_FILE);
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
    let listed = |names: &[String], arm: Arm| Arm::listed(names).any(|a| a == arm);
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
            .filter(|&c| !experiment_record(&results, &arm_name(arm, c), s).exists())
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
    let path = experiment_record(results, GENERALIST_RECORDS, s);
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
    let path = phase.join(METRICS_FILE);
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(crate::training::metrics_rows(&text)
        .iter()
        .filter_map(|(_, r)| r.as_ref().map(|r| r.steps))
        .next_back()
        .unwrap_or(0))
}

/// An arm's folder and record name: the arm, or for its phase-2 control the arm + suffix.
fn arm_name(arm: Arm, control: bool) -> String {
    ArmRun { arm, control }.to_string()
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
    let path = experiment_record(results, &name, s);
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
    let rec = arm_record(&run, ArmRun { arm, control }, s, wall_s, finetune)?;
    std::fs::create_dir_all(path.parent().expect("has a parent"))?;
    write_json(&path, &rec)
}

/// The arm's record from its finished run directory.
fn arm_record(run: &Run, who: ArmRun, s: u64, wall_s: f64, finetune: bool) -> Result<ArmRecord> {
    let arm = who.arm;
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
            let part = run.saved_partition()?;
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
        arm: who,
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
