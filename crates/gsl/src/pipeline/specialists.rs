//! Stage 4, the specialists: one PPO run per group from the generalist's weights, and the
//! budget-matched control that keeps training the generalist instead.

use super::config;
use super::layout::{Phase, RESULT_FILE, SUMMARY_FILE};
use super::lock;
use super::records::{PartitionRecord, RunSummary, SpecialistRecord};
use super::run::Run;
use super::slurm;
use crate::fsio::{read_json, write_json};
use crate::training::evaluate;
use anyhow::{bail, Context, Result};
use gsl_rl::Agent;
use rayon::prelude::*;

impl Run {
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
        let part = self.saved_partition()?;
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
}
