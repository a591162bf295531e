//! `gsl run`: the whole GSL-PCD pipeline in a run directory, resumable at any point.

use crate::pipeline::config::{load_settings, ExecutorKind, Preset, RunConfig};
use crate::pipeline::layout;
use crate::pipeline::lock::DirLock;
use crate::pipeline::progress::Progress;
use crate::pipeline::{Run, RunSummary};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Built-in starting point (a new run defaults to quick).
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// Run directory (default: runs/<preset>). An existing one is resumed.
    #[arg(long, value_name = "DIR")]
    pub run_dir: Option<PathBuf>,
    /// TOML over the preset; see `gsl run --print-config` for every key.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Root seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Specialists trained at once by the local executor (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Where specialists run: this machine or a Slurm job array (overrides [executor] kind).
    #[arg(long, value_enum)]
    pub executor: Option<ExecutorKind>,
    #[command(flatten)]
    pub task: super::env::TaskArgs,
    /// Print the resolved config and exit.
    #[arg(long)]
    pub print_config: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

impl RunArgs {
    /// The config these flags ask for, or None when they ask for none (resume as saved).
    pub fn requested(&self) -> Result<Option<RunConfig>> {
        if self.preset.is_none() && self.config.is_none() && self.seed.is_none() && !self.task.any() {
            return Ok(None);
        }
        let base = RunConfig::preset(self.preset.unwrap_or(Preset::Quick));
        // The file's keys, then the flags' over them, then both over the preset.
        let mut cfg = load_settings(&base, self.config.as_deref(), self.task.overlay()?)?;
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        Ok(Some(cfg))
    }

    /// The run directory, by default `runs/<prefix><preset>`.
    pub fn dir(&self, prefix: &str) -> PathBuf {
        self.run_dir.clone().unwrap_or_else(|| {
            let preset = match self.preset.unwrap_or(Preset::Quick) {
                Preset::Quick => "quick",
                Preset::Paper => "paper",
            };
            layout::default_run_dir(prefix, preset)
        })
    }
}

pub fn run(args: &RunArgs) -> Result<()> {
    let requested = args.requested()?;
    if args.print_config {
        out!("{}", requested.unwrap_or_else(|| RunConfig::preset(Preset::Quick)).to_toml())?;
        return Ok(());
    }
    let dir = args.dir("");
    let (_lock, mut run) =
        locked(&dir, "a gsl run", |d| Run::open(d, requested, Progress::new(args.quiet || args.json)))?;
    if let Some(j) = args.jobs {
        run.cfg.executor.jobs = j;
    }
    if let Some(e) = args.executor {
        run.cfg.executor.kind = e;
    }
    let t0 = std::time::Instant::now();
    let summary = run.execute()?;
    crate::report::write(&dir)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        print_summary(&summary)?;
        outln!(
            "run directory {} ({:.0} s); report in {}",
            dir.display(),
            t0.elapsed().as_secs_f64(),
            dir.join(layout::REPORT_FILE).display()
        )?;
    }
    Ok(())
}

/// Runs `open` on `dir` under its lock, so a second driver on the same directory fails at
/// once. If `open` fails, what this call added goes again, and only that, while it still holds
/// the lock: the lock file if it made it, then the directory if it made it and nothing else is
/// inside (a bad config or objects folder leaves nothing behind; results always stay). A call
/// turned away by the lock removes nothing: the directory and the lock are the holder's.
fn locked<T>(dir: &Path, what: &str, open: impl FnOnce(&Path) -> Result<T>) -> Result<(DirLock, T)> {
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    }
    // `create_dir`, not `create_dir_all`: of two starts racing on a new directory, exactly one
    // learns that it made it.
    let made_dir = match std::fs::create_dir(dir) {
        Ok(()) => true,
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => false,
        Err(e) => return Err(e).with_context(|| format!("cannot create {}", dir.display())),
    };
    let lock_path = dir.join(crate::pipeline::layout::LOCK_FILE);
    let made_lock = !lock_path.exists();
    let lock = DirLock::acquire(dir, what)?;
    match open(dir) {
        Ok(value) => Ok((lock, value)),
        Err(e) => {
            // (A directory this call made holds a lock file it made too.)
            if made_lock {
                let _ = std::fs::remove_file(&lock_path);
            }
            if made_dir {
                // Fails, and so keeps the directory, if anything but our own files is inside.
                crate::pipeline::run::remove_own_temporaries(dir);
                let _ = std::fs::remove_dir(dir);
            }
            drop(lock);
            Err(e)
        }
    }
}

fn print_summary(s: &RunSummary) -> Result<(), crate::Error> {
    let pct = crate::percent::percent;
    outln!(
        "generalist: mean {} median {} over {} variations",
        pct(s.generalist.mean),
        pct(s.generalist.median),
        s.generalist.count
    )?;
    outln!("selected {} variations for the specialists, groups {:?}", s.selected, s.group_sizes)?;
    outln!(
        "selected variations: generalist {} -> specialists {} -> fine-tuned {}",
        pct(s.selected_generalist),
        pct(s.selected_specialists),
        s.selected_final.map_or("-".into(), pct)
    )?;
    if let (Some(f), Some(d)) = (&s.final_all, s.demo_episodes) {
        outln!("fine-tuned on all: mean {} median {} ({d} demo episodes)", pct(f.mean), pct(f.median))?;
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Only build the tables (experiment.md, experiment.json, experiment.png) from the result
    /// files of an experiment's `results/` folder, or a committed copy of one, into that folder.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["run_dir", "config", "preset", "seed", "generalist_from"])]
    pub tables_from: Option<PathBuf>,
    /// Take the first seed's generalist and evaluation from a finished `gsl run` directory
    /// instead of training them (its seed, [suite], [task], [ppo], [generalist] and [eval] must
    /// be the experiment's; without --preset/--config the run's own config is used). The
    /// generalist's wall time in the tables then counts only this experiment's work.
    #[arg(long, value_name = "RUN_DIR")]
    pub generalist_from: Option<PathBuf>,
}

/// `gsl experiment`: the paper's partition comparison, one generalist per seed, with controls
/// and intervals.
pub fn experiment(args: &ExperimentArgs) -> Result<()> {
    if let Some(results) = &args.tables_from {
        let (res, md) = crate::pipeline::experiment::write_tables(results, results)?;
        crate::report::plots::experiment_plot(&results.join(layout::EXPERIMENT_PNG), &res)?;
        if args.run.json {
            out!("{}", std::fs::read_to_string(results.join(layout::EXPERIMENT_JSON))?)?;
        } else {
            out!("{md}")?;
        }
        return Ok(());
    }
    let generalist_from = args.generalist_from.as_deref();
    let args = &args.run;
    let requested = args.requested()?;
    if args.print_config {
        out!("{}", requested.unwrap_or_else(|| RunConfig::preset(Preset::Quick)).to_toml())?;
        return Ok(());
    }
    let dir = args.dir("experiment-");
    let t0 = std::time::Instant::now();
    let (_lock, (res, md)) = locked(&dir, "a gsl experiment", |d| {
        crate::pipeline::experiment::run_experiment(
            d,
            requested,
            generalist_from,
            Progress::new(args.quiet || args.json),
            args.jobs,
            args.executor,
        )
    })?;
    crate::report::plots::experiment_plot(&dir.join(layout::EXPERIMENT_PNG), &res)?;
    if args.json {
        out!("{}", std::fs::read_to_string(dir.join(layout::EXPERIMENT_JSON))?)?;
    } else {
        out!("{md}")?;
        outln!("\nexperiment directory {} ({:.0} s)", dir.display(), t0.elapsed().as_secs_f64())?;
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct SpecialistArgs {
    /// The run directory (shared with the driver).
    #[arg(long, value_name = "DIR")]
    pub run_dir: PathBuf,
    /// Which specialist (0-based group index).
    #[arg(long)]
    pub index: usize,
}

/// `gsl specialist`: trains and evaluates exactly one specialist of a run (what each Slurm
/// array task runs); resumes from its own checkpoint.
pub fn specialist(args: &SpecialistArgs) -> Result<()> {
    if !args.run_dir.join(crate::pipeline::layout::CONFIG_FILE).exists() {
        anyhow::bail!("{}: not a run directory (no config.toml)", args.run_dir.display());
    }
    let run = Run::open(&args.run_dir, None, Progress::new(false))?;
    // One trainer per specialist (its phase's lock, taken inside): a second one on the same
    // phase (a requeued array task, or this beside the local driver) fails at once.
    let r = run.specialist_task(args.index)?;
    outln!(
        "specialist-{}: mean success {:.1}% on {} variations",
        r.index,
        100.0 * r.mean_success,
        r.variations.len()
    )?;
    Ok(())
}
