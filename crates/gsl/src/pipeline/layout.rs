//! The run directory's layout: every phase, path and file name of a run is defined here and
//! nowhere else.
//!
//! ```text
//! DIR/config.toml            the resolved config            (CONFIG_FILE)
//! DIR/gsl-run.json           the marker: kind, config hash  (MARKER_FILE)
//! DIR/summary.json           the run's summary              (SUMMARY_FILE)
//! DIR/phases/<phase>/DONE    a finished phase               (DONE_FILE)
//!   generalist/, specialist-K/, continued/, finetune/: checkpoints, metrics.csv, tb/
//!   eval/, final-eval/: table.json, table.csv
//!   partition/: partition.json, features.npy
//!   specialist-K/, continued/: result.json
//!   demos/: demos.safetensors, demos.json
//! DIR/.lock                  held while a process works here (LOCK_FILE)
//! DIR/report.md              `gsl report`'s page, its plots and episode GIFs beside it
//! DIR/phases/slurm.json      the Slurm executor's submitted jobs (SLURM_STATE_FILE)
//! DIR/phases/specialist-K/slurm-JOB_K.out   a Slurm task's log
//! ```
//!
//! A training folder (a phase above, or `gsl train --out DIR`): the checkpoint (`gsl_rl`'s
//! format), `config.toml`, `metrics.csv` (METRICS_FILE) and `tb/` (TB_DIR).
//!
//! An experiment directory (`gsl experiment --dir DIR`):
//!
//! ```text
//! DIR/seeds/seed-S/shared/   seed S's run directory: generalist, Table 1, partitions
//! DIR/seeds/seed-S/arms/     each arm's specialists and fine-tune, as run directories
//! DIR/results/<arm>/seed-S.json   one arm's record for seed S (generalist/: the shared run's)
//! DIR/<any>/wall-seconds     wall time spent in that folder, summed over resumes
//! DIR/experiment.json, .md, .png   the tables (also written beside `--tables-from` records)
//! ```
//!
//! Without `--run-dir`, `gsl run` uses `runs/<preset>` and `gsl experiment`
//! `runs/experiment-<preset>` ([`default_run_dir`]).

use std::fmt;
use std::path::{Path, PathBuf};

pub const CONFIG_FILE: &str = "config.toml";
/// Marks a folder as a gsl run directory (its kind and the hash of its config).
pub const MARKER_FILE: &str = "gsl-run.json";
pub const SUMMARY_FILE: &str = "summary.json";
pub const PHASES_DIR: &str = "phases";
pub const DONE_FILE: &str = "DONE";
pub const TABLE_FILE: &str = "table.json";
pub const TABLE_CSV: &str = "table.csv";
pub const PARTITION_FILE: &str = "partition.json";
/// A trained-and-evaluated phase's record (a specialist, the continued generalist).
pub const RESULT_FILE: &str = "result.json";
pub const DEMOS_FILE: &str = "demos.safetensors";
pub const DEMOS_JSON: &str = "demos.json";
/// Held while a process works in the directory.
pub const LOCK_FILE: &str = ".lock";
/// The partition phase's features (with its ids sidecar, `gsl_features`' file rule).
pub const FEATURES_NPY: &str = "features.npy";
/// One row per PPO update, in every training folder.
pub const METRICS_FILE: &str = "metrics.csv";
/// TensorBoard event files, in every training folder.
pub const TB_DIR: &str = "tb";
/// What every event file's name starts with (TensorBoard reads files named `*tfevents*`).
pub const TB_EVENT_PREFIX: &str = "events.out.tfevents.";

/// The event file a phase (re)starts in `tb/` after `rows` kept metrics rows: numbered by them,
/// so a resume's file sorts after the one it replaces.
pub fn tb_event_file(tb: &Path, rows: usize) -> PathBuf {
    tb.join(format!("{TB_EVENT_PREFIX}{rows:010}.gsl"))
}

/// `gsl report`'s page, in the run directory.
pub const REPORT_FILE: &str = "report.md";
/// The report's plots, in the run directory beside `report.md`.
pub const LEARNING_CURVES_PNG: &str = "learning_curves.png";
pub const SUCCESS_PER_VARIATION_PNG: &str = "success_per_variation.png";
pub const FEATURE_PLANE_PNG: &str = "feature_plane.png";
pub const GROUPS_GALLERY_PNG: &str = "groups_gallery.png";
pub const GROUPS_FAUCETS_PNG: &str = "groups_faucets.png";

/// The report's episode of group `g` by `phase`'s policy (beside `report.md`).
pub fn episode_gif(g: usize, phase: Phase) -> String {
    let who = if phase == Phase::Generalist { "generalist" } else { "specialist" };
    format!("group-{g}-{who}.gif")
}

/// The Slurm executor's state, under `phases/`.
pub const SLURM_STATE_FILE: &str = "slurm.json";

/// Slurm's log of array task `index` of job `job`, in that specialist's phase folder.
pub fn slurm_log(phase_dir: &Path, job: &str, index: usize) -> PathBuf {
    phase_dir.join(format!("slurm-{job}_{index}.out"))
}

/// Where runs go without `--run-dir`: `runs/<prefix><preset>`.
pub fn default_run_dir(prefix: &str, preset: &str) -> PathBuf {
    PathBuf::from("runs").join(format!("{prefix}{preset}"))
}

/// The run directory a phase's training folder belongs to (`DIR/phases/<phase>` → `DIR`), as
/// a path that exists only if the folder is one.
pub fn run_dir_of_phase(phase_dir: &Path) -> PathBuf {
    phase_dir.join("..").join("..")
}

/// An experiment's tables, in its directory (or beside the records `--tables-from` reads).
pub const EXPERIMENT_JSON: &str = "experiment.json";
pub const EXPERIMENT_MD: &str = "experiment.md";
pub const EXPERIMENT_PNG: &str = "experiment.png";

/// An experiment's records, one folder per arm.
pub const RESULTS_DIR: &str = "results";
/// The records folder of the shared generalist (beside the arms' folders).
pub const GENERALIST_RECORDS: &str = "generalist";
/// Wall time spent in a folder, summed over resumes.
pub const WALL_SECONDS_FILE: &str = "wall-seconds";

/// Older experiments kept one generalist for every seed in `DIR/shared/` (refused now).
pub const LEGACY_EXPERIMENT_SHARED: &str = "shared";

/// Seed `s`'s folder of an experiment directory.
pub fn experiment_seed_dir(dir: &Path, s: u64) -> PathBuf {
    dir.join("seeds").join(format!("seed-{s}"))
}

/// Seed `s`'s shared run directory (generalist, Table 1, partitions).
pub fn experiment_shared_dir(dir: &Path, s: u64) -> PathBuf {
    experiment_seed_dir(dir, s).join("shared")
}

/// The folder of seed `s`'s arms.
pub fn experiment_arms_dir(dir: &Path, s: u64) -> PathBuf {
    experiment_seed_dir(dir, s).join("arms")
}

/// Where an arm's record for seed `s` lives under `results`.
pub fn experiment_record(results: &Path, arm: &str, s: u64) -> PathBuf {
    results.join(arm).join(format!("seed-{s}.json"))
}

/// Whether a file name under `results/<arm>/` is a seed's record.
pub fn is_experiment_record(name: &str) -> bool {
    name.starts_with("seed-") && name.ends_with(".json")
}

/// One phase of a run. Its name is its folder under `phases/` and the name of its seed stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Phase {
    Generalist,
    Eval,
    Partition,
    Specialist(usize),
    /// The continued generalist (an experiment's control arm).
    Continued,
    Demos,
    Finetune,
    FinalEval,
}

impl Phase {
    pub fn name(&self) -> String {
        match self {
            Phase::Generalist => "generalist".into(),
            Phase::Eval => "eval".into(),
            Phase::Partition => "partition".into(),
            Phase::Specialist(i) => format!("specialist-{i}"),
            Phase::Continued => "continued".into(),
            Phase::Demos => "demos".into(),
            Phase::Finetune => "finetune".into(),
            Phase::FinalEval => "final-eval".into(),
        }
    }

    /// The phase a folder name under `phases/` holds.
    pub fn parse(name: &str) -> Option<Phase> {
        Some(match name {
            "generalist" => Phase::Generalist,
            "eval" => Phase::Eval,
            "partition" => Phase::Partition,
            "continued" => Phase::Continued,
            "demos" => Phase::Demos,
            "finetune" => Phase::Finetune,
            "final-eval" => Phase::FinalEval,
            _ => Phase::Specialist(name.strip_prefix("specialist-")?.parse().ok()?),
        })
    }

    /// Phases that train a policy (they hold a checkpoint and metrics.csv).
    pub fn trains(&self) -> bool {
        matches!(self, Phase::Generalist | Phase::Specialist(_) | Phase::Continued | Phase::Finetune)
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// `DIR/phases`.
pub fn phases_dir(run: &Path) -> PathBuf {
    run.join(PHASES_DIR)
}

/// `DIR/phases/<phase>`.
pub fn phase_dir(run: &Path, phase: Phase) -> PathBuf {
    phases_dir(run).join(phase.name())
}

/// The phase has its DONE marker.
pub fn is_done(run: &Path, phase: Phase) -> bool {
    phase_dir(run, phase).join(DONE_FILE).exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for p in [
            Phase::Generalist,
            Phase::Eval,
            Phase::Partition,
            Phase::Specialist(0),
            Phase::Specialist(12),
            Phase::Continued,
            Phase::Demos,
            Phase::Finetune,
            Phase::FinalEval,
        ] {
            assert_eq!(Phase::parse(&p.name()), Some(p));
        }
        for bad in ["specialist-", "specialist-x", "tb", "generalist.copying"] {
            assert_eq!(Phase::parse(bad), None);
        }
    }
}
