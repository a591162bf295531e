//! The Slurm executor: the specialists of a run as one `sbatch` job array, one array task per
//! specialist, each running `gsl specialist --run-dir D --index K` (which trains and evaluates
//! exactly that specialist and writes only `phases/specialist-K/`). The driver records the job
//! ids in `phases/slurm.json`, polls `squeue` and `sacct` (never sleeping blind for a task's
//! length), resubmits failed tasks up to `max_retries` times (a task resumes from its own last
//! checkpoint), and returns when every specialist has its DONE marker. A killed driver run
//! again waits on the job ids still queued or running and submits only what is missing.

use super::config::SlurmConfig;
use super::layout::{self, Phase, DONE_FILE};
use super::progress::{PhaseBar, Progress};
use crate::fsio::write_atomic;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// How long a submitted job may stay unknown to both squeue and sacct (accounting lags a fresh
/// submission) before it counts as lost.
const UNKNOWN_GRACE: Duration = Duration::from_secs(60);

/// What the executor needs of a run, and no more (it sits below the pipeline, which calls it):
/// where the run directory is, how to submit, the specialists' budget for the progress bars,
/// and where to report.
pub struct SpecialistArray<'a> {
    pub run_dir: &'a Path,
    pub cfg: &'a SlurmConfig,
    pub steps: u64,
    pub progress: &'a Progress,
}

impl SpecialistArray<'_> {
    fn phase_dir(&self, index: usize) -> PathBuf {
        layout::phase_dir(self.run_dir, Phase::Specialist(index))
    }
}

/// What the driver remembers between invocations.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SlurmState {
    /// Per specialist index: the Slurm job ids it was submitted under, oldest first.
    pub submissions: BTreeMap<usize, Vec<String>>,
}

/// A task's state as Slurm reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskState {
    Queued(String),
    Running,
    Completed,
    /// FAILED, CANCELLED, TIMEOUT, OUT_OF_MEMORY, NODE_FAIL, PREEMPTED, BOOT_FAIL, DEADLINE.
    Failed {
        state: String,
        exit: String,
    },
    /// Neither squeue nor sacct knows the task (yet).
    Unknown,
}

fn tool(name: &str) -> Result<Command> {
    let found = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join(name).is_file()))
        .unwrap_or(false);
    if !found {
        bail!("the slurm executor needs `{name}`, which is not on PATH (is this a Slurm login node? use [executor] kind = \"local\" otherwise)");
    }
    Ok(Command::new(name))
}

fn output(mut cmd: Command) -> Result<String> {
    let what = format!("{cmd:?}");
    let out = cmd.output().with_context(|| format!("cannot run {what}"))?;
    if !out.status.success() {
        bail!("{what} failed ({}): {}", out.status, String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Parses `squeue -h -r -o %i|%T` or `sacct -X -n -P -o JobID,State,ExitCode` lines of one job
/// into per-array-index states.
pub fn parse_states(job: &str, squeue: &str, sacct: &str) -> BTreeMap<usize, TaskState> {
    let mut out = BTreeMap::new();
    let index = |id: &str| -> Option<usize> {
        let (j, i) = id.split_once('_')?;
        (j == job).then(|| i.parse().ok()).flatten()
    };
    for line in sacct.lines() {
        let f: Vec<&str> = line.split('|').collect();
        let (Some(i), Some(state)) = (f.first().and_then(|id| index(id)), f.get(1)) else { continue };
        // "CANCELLED by 0" → "CANCELLED".
        let state = state.split_whitespace().next().unwrap_or("").to_string();
        let exit = f.get(2).unwrap_or(&"").to_string();
        let st = match state.as_str() {
            "COMPLETED" => TaskState::Completed,
            "RUNNING" | "COMPLETING" => TaskState::Running,
            "PENDING" | "REQUEUED" | "RESIZING" | "SUSPENDED" => TaskState::Queued(state),
            _ => TaskState::Failed { state, exit },
        };
        out.insert(i, st);
    }
    // squeue is live; it wins over accounting, which may lag.
    for line in squeue.lines() {
        let Some((id, state)) = line.trim().split_once('|') else { continue };
        let Some(i) = index(id) else { continue };
        let st = match state {
            "RUNNING" | "COMPLETING" => TaskState::Running,
            "PENDING" | "CONFIGURING" | "REQUEUED" | "SUSPENDED" => TaskState::Queued(state.to_string()),
            _ => continue,
        };
        out.insert(i, st);
    }
    out
}

fn query(job: &str) -> Result<BTreeMap<usize, TaskState>> {
    let mut sq = tool("squeue")?;
    sq.args(["-h", "-r", "-j", job, "-o", "%i|%T"]);
    // squeue errors on a job id it has forgotten; that is not a failure here.
    let squeue = output(sq).unwrap_or_default();
    let mut sa = tool("sacct")?;
    sa.args(["-X", "-n", "-P", "-j", job, "-o", "JobID,State,ExitCode"]);
    let sacct = output(sa).unwrap_or_default();
    Ok(parse_states(job, &squeue, &sacct))
}

fn log_path(run: &SpecialistArray, index: usize, job: &str) -> PathBuf {
    layout::slurm_log(&run.phase_dir(index), job, index)
}

fn submit(run: &SpecialistArray, indices: &[usize]) -> Result<String> {
    let cfg = run.cfg;
    let gsl = if cfg.gsl.is_empty() {
        std::env::current_exe().context("cannot find the gsl executable")?
    } else {
        PathBuf::from(&cfg.gsl)
    };
    let dir = std::fs::canonicalize(run.run_dir)?;
    for &i in indices {
        // Slurm opens the output file before the task starts; its folder must exist.
        std::fs::create_dir_all(run.phase_dir(i))?;
    }
    let array: Vec<String> = indices.iter().map(|i| i.to_string()).collect();
    let mut cmd = tool("sbatch")?;
    cmd.arg("--parsable")
        .arg(format!("--array={}", array.join(",")))
        .arg("--job-name=gsl-specialist")
        .arg(format!("--cpus-per-task={}", cfg.cpus_per_task.max(1)))
        .arg(format!("--output={}/phases/specialist-%a/slurm-%A_%a.out", dir.display()));
    if !cfg.partition.is_empty() {
        cmd.arg(format!("--partition={}", cfg.partition));
    }
    if !cfg.account.is_empty() {
        cmd.arg(format!("--account={}", cfg.account));
    }
    if !cfg.time.is_empty() {
        cmd.arg(format!("--time={}", cfg.time));
    }
    cmd.args(&cfg.extra_args);
    let mut wrap = std::ffi::OsString::from("--wrap=");
    wrap.push(wrap_command(&gsl, &dir, cfg.cpus_per_task.max(1)));
    cmd.arg(wrap);
    let out = output(cmd).context("sbatch refused the specialists' job array")?;
    // --parsable prints "jobid" or "jobid;cluster".
    let job = out.trim().split(';').next().unwrap_or("").to_string();
    if job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {out:?}, not a job id");
    }
    Ok(job)
}

/// The shell command a Slurm array task runs (`sbatch --wrap` hands it to `sh`): every path in
/// it single-quoted by [`sh_quote`], so no byte of a path is ever read as shell syntax.
fn wrap_command(gsl: &Path, run_dir: &Path, threads: usize) -> std::ffi::OsString {
    let mut line = std::ffi::OsString::from(format!("RAYON_NUM_THREADS={threads} exec "));
    line.push(sh_quote(gsl.as_os_str()));
    line.push(" specialist --run-dir ");
    line.push(sh_quote(run_dir.as_os_str()));
    line.push(" --index $SLURM_ARRAY_TASK_ID");
    line
}

/// POSIX shell quoting: inside single quotes every byte is literal but the quote itself, which
/// closes the quotes, is written as `\'` and reopens them. Safe for any byte but NUL (which no
/// path or argument can hold).
fn sh_quote(s: &std::ffi::OsStr) -> std::ffi::OsString {
    use std::os::unix::ffi::{OsStrExt, OsStringExt};
    let mut out = vec![b'\''];
    for &b in s.as_bytes() {
        if b == b'\'' {
            out.extend_from_slice(b"'\\''");
        } else {
            out.push(b);
        }
    }
    out.push(b'\'');
    std::ffi::OsString::from_vec(out)
}

fn save_state(path: &Path, state: &SlurmState) -> Result<()> {
    write_atomic(path, serde_json::to_string_pretty(state)?.as_bytes())
}

/// Trains the specialists `indices` on Slurm and returns when each has its DONE marker.
pub fn run_specialists(run: &SpecialistArray, indices: &[usize]) -> Result<()> {
    let cfg = run.cfg;
    let state_path = layout::phases_dir(run.run_dir).join(layout::SLURM_STATE_FILE);
    let mut state: SlurmState = match std::fs::read_to_string(&state_path) {
        Ok(t) => serde_json::from_str(&t).with_context(|| format!("{}: unreadable", state_path.display()))?,
        Err(_) => SlurmState::default(),
    };
    let done = |i: usize| run.phase_dir(i).join(DONE_FILE).exists();
    let poll = Duration::from_secs_f64(cfg.poll_seconds.max(0.05));
    let mut last_seen: BTreeMap<usize, TaskState> = BTreeMap::new();
    // Per task: a progress bar fed from the metrics.csv the task writes, and its rows shown.
    let mut bars: BTreeMap<usize, PhaseBar> = indices
        .iter()
        .filter(|&&i| !done(i))
        .map(|&i| (i, run.progress.bar(&Phase::Specialist(i).name(), run.steps, 0)))
        .collect();
    let mut rows_shown: BTreeMap<usize, usize> = BTreeMap::new();
    // When each job was first unknown to both squeue and sacct.
    let mut first_unknown: BTreeMap<String, std::time::Instant> = BTreeMap::new();
    loop {
        let pending: Vec<usize> = indices.iter().copied().filter(|&i| !done(i)).collect();
        for i in indices.iter().filter(|&&i| done(i)) {
            if let Some(b) = bars.remove(i) {
                b.finish("done");
            }
        }
        if pending.is_empty() {
            return Ok(());
        }
        // Where each pending task stands, by its latest submission.
        let mut jobs: BTreeMap<String, BTreeMap<usize, TaskState>> = BTreeMap::new();
        let mut to_submit = Vec::new();
        for &i in &pending {
            let Some(job) = state.submissions.get(&i).and_then(|v| v.last()).cloned() else {
                to_submit.push(i);
                continue;
            };
            if !jobs.contains_key(&job) {
                jobs.insert(job.clone(), query(&job)?);
            }
            let st = jobs[&job].get(&i).cloned().unwrap_or(TaskState::Unknown);
            if last_seen.get(&i) != Some(&st) {
                run.progress.say(&format!("{}: slurm job {job}_{i} {}", Phase::Specialist(i), describe(&st)));
                last_seen.insert(i, st.clone());
            }
            match st {
                TaskState::Queued(_) | TaskState::Running => {}
                // Accounting can lag a fresh submission: a job unknown to both tools counts as
                // queued for a while, then as lost.
                TaskState::Unknown => {
                    let since = *first_unknown.entry(job.clone()).or_insert_with(std::time::Instant::now);
                    if since.elapsed() >= UNKNOWN_GRACE {
                        let attempts = state.submissions[&i].len();
                        fail_or_retry(run, i, &job, attempts, "UNKNOWN", "-", &mut to_submit)?;
                    }
                }
                TaskState::Completed => {
                    // The task exits 0 only after its DONE marker; a COMPLETED task without one
                    // wrote elsewhere (another run directory?) or was cut short.
                    if !done(i) {
                        let attempts = state.submissions[&i].len();
                        fail_or_retry(
                            run,
                            i,
                            &job,
                            attempts,
                            "COMPLETED without DONE",
                            "0:0",
                            &mut to_submit,
                        )?;
                    }
                }
                TaskState::Failed { state: s, exit } => {
                    let attempts = state.submissions[&i].len();
                    fail_or_retry(run, i, &job, attempts, &s, &exit, &mut to_submit)?;
                }
            }
        }
        if !to_submit.is_empty() {
            let job = submit(run, &to_submit)?;
            for &i in &to_submit {
                state.submissions.entry(i).or_default().push(job.clone());
                last_seen.remove(&i);
            }
            save_state(&state_path, &state)?;
            let list: Vec<String> = to_submit.iter().map(|i| i.to_string()).collect();
            run.progress.say(&format!("slurm: submitted job array {job} for specialists {}", list.join(",")));
            continue;
        }
        for &i in &pending {
            let curve = crate::training::curve(&run.phase_dir(i).join(layout::METRICS_FILE));
            if curve.len() > rows_shown.get(&i).copied().unwrap_or(0) {
                let &(steps, success_rate, mean_return) = curve.last().expect("non-empty");
                let stats = gsl_rl::UpdateStats {
                    update: curve.len() as u64,
                    steps,
                    success_rate,
                    mean_return,
                    ..Default::default()
                };
                if let Some(b) = bars.get(&i) {
                    b.update(&stats);
                }
                rows_shown.insert(i, curve.len());
            }
        }
        std::thread::sleep(poll);
    }
}

fn fail_or_retry(
    run: &SpecialistArray,
    i: usize,
    job: &str,
    attempts: usize,
    slurm_state: &str,
    exit: &str,
    to_submit: &mut Vec<usize>,
) -> Result<()> {
    let cfg = run.cfg;
    let log = log_path(run, i, job);
    if attempts > cfg.max_retries {
        bail!(
            "specialist-{i} failed on every one of its {attempts} attempts; the last, Slurm job {job}_{i}, ended {slurm_state} (exit {exit}); its log is {}. The run directory is resumable: fix the cause and run `gsl run --run-dir {}` again",
            log.display(),
            run.run_dir.display()
        );
    }
    run.progress.say(&format!(
        "specialist-{i}: job {job}_{i} ended {slurm_state} (exit {exit}, log {}); resubmitting ({} of {} retries)",
        log.display(),
        attempts,
        cfg.max_retries
    ));
    to_submit.push(i);
    Ok(())
}

fn describe(s: &TaskState) -> String {
    match s {
        TaskState::Queued(r) => format!("queued ({r})"),
        TaskState::Running => "running".into(),
        TaskState::Completed => "completed".into(),
        TaskState::Failed { state, exit } => format!("{state} (exit {exit})"),
        TaskState::Unknown => "not yet known to squeue/sacct".into(),
    }
}

#[cfg(test)]
mod tests {

    /// Every byte 1–255 in a run directory's name reaches the specialist as itself, and none runs
    /// as shell syntax: the wrap line run by `sh` as `sbatch --wrap` runs it, with a stand-in gsl
    /// that writes its arguments to a file.
    #[test]
    fn the_wrap_line_passes_every_byte_of_a_path_literally() {
        use std::os::unix::ffi::OsStrExt;
        let tmp = tempfile::tempdir().unwrap();
        let fake = tmp.path().join("gsl it's");
        let args_file = tmp.path().join("args");
        std::fs::write(&fake, format!("#!/bin/sh\nprintf '%s\\0' \"$@\" > '{}'\n", args_file.display()))
            .unwrap();
        std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        let mut names: Vec<Vec<u8>> = (1u8..=255).map(|b| vec![b'r', b, b'x']).collect();
        names.push(b"q'$(touch PWNED)'x".to_vec());
        names.push(b"a b\"c\\d`e`;f|g&h\n$HOME".to_vec());
        for name in names {
            let dir = std::path::PathBuf::from(std::ffi::OsStr::from_bytes(&name));
            let line = wrap_command(&fake, &dir, 2);
            let status = std::process::Command::new("sh")
                .arg("-c")
                .arg(&line)
                .current_dir(tmp.path())
                .env("SLURM_ARRAY_TASK_ID", "3")
                .status()
                .unwrap();
            assert!(status.success(), "{name:?}");
            let got = std::fs::read(&args_file).unwrap();
            let mut want = b"specialist\0--run-dir\0".to_vec();
            want.extend_from_slice(&name);
            want.extend_from_slice(b"\0--index\x003\0");
            assert_eq!(got, want, "{name:?}");
            assert!(!tmp.path().join("PWNED").exists(), "{name:?} ran a command");
        }
    }
    use super::*;

    #[test]
    fn states_come_from_sacct_and_squeue_wins() {
        let sacct = "12_0|COMPLETED|0:0\n12_1|CANCELLED by 0|0:15\n12_2|PENDING|0:0\n13_0|FAILED|1:0\n";
        let squeue = "12_2|RUNNING\n";
        let s = parse_states("12", squeue, sacct);
        assert_eq!(s[&0], TaskState::Completed);
        assert_eq!(s[&1], TaskState::Failed { state: "CANCELLED".into(), exit: "0:15".into() });
        assert_eq!(s[&2], TaskState::Running);
        assert_eq!(s.len(), 3, "job 13's task is not job 12's");
    }
}
