//! The Slurm executor against a real one-node Slurm (`scripts/slurm-up.sh` starts one; CI does).
//! Without a running Slurm these tests fail and say so: they are never skipped silently.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{gsl, ok, p, result_files, TINY};

fn require_slurm() {
    let up = Command::new("sinfo").args(["-h", "-o", "%T"]).output();
    match up {
        Ok(o) if o.status.success() && !String::from_utf8_lossy(&o.stdout).trim().is_empty() => {}
        Ok(o) => panic!(
            "Slurm is installed but not answering (sinfo: {}); start it with `bash scripts/slurm-up.sh`",
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!(
            "Slurm is not available here ({e}); start a one-node Slurm with `bash scripts/slurm-up.sh`"
        ),
    }
    let acct = Command::new("sacct").args(["-n", "-X", "-S", "now-1minutes"]).output().unwrap();
    assert!(
        acct.status.success(),
        "sacct does not work (is slurmdbd up?): {}",
        String::from_utf8_lossy(&acct.stderr).trim()
    );
}

/// TINY for 3 specialists (shortened when `short`), `extra` lines appended to its last table,
/// [executor.slurm].
fn config(dir: &Path, short: bool, extra: &str) -> PathBuf {
    let c = dir.join("tiny.toml");
    // Three specialists (common's TINY with k = 3), long enough to be caught mid-training.
    let mut text = TINY
        .replace("k = 2", "k = 3")
        .replace("steps = 6000", "steps = 12000")
        .replace("max_episodes = 10", "max_episodes = 20")
        + "[executor.slurm]\ncpus_per_task = 1\npoll_seconds = 0.3\n";
    if short {
        text = text.replace("steps = 30000", "steps = 2000").replace("steps = 12000", "steps = 2000");
    }
    std::fs::write(&c, format!("{text}{extra}")).unwrap();
    c
}

fn sacct(job: &str) -> Vec<(String, String)> {
    let o = Command::new("sacct").args(["-X", "-n", "-P", "-j", job, "-o", "JobID,State"]).output().unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| {
            l.split_once('|')
                .map(|(a, b)| (a.to_string(), b.split_whitespace().next().unwrap_or("").to_string()))
        })
        .collect()
}

fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < Duration::from_secs(300), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn slurm_array_with_a_killed_driver_and_a_cancelled_task_matches_the_local_executor() {
    require_slurm();
    let dir = tempfile::tempdir_in(std::env::temp_dir()).unwrap();
    let cfg = config(dir.path(), false, "");
    let (local, run) = (dir.path().join("local"), dir.path().join("slurm"));
    ok(gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&local), "--quiet"]).output().unwrap());

    let args = ["run", "--config", p(&cfg), "--run-dir", p(&run), "--executor", "slurm"];
    let mut driver = gsl().args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let state = run.join("phases/slurm.json");
    // Once specialist 1 is training (its first checkpoint exists), kill the driver, then
    // cancel that task with scancel.
    wait_for("specialist 1 to start training", || {
        run.join("phases/specialist-1/checkpoint.safetensors").exists()
            || driver.try_wait().unwrap().is_some_and(|s| panic!("driver ended early: {s}"))
    });
    driver.kill().unwrap();
    driver.wait().unwrap();
    let first: Value = serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    let job = first["submissions"]["1"][0].as_str().unwrap().to_string();
    assert!(Command::new("scancel").arg(format!("{job}_1")).status().unwrap().success());
    wait_for("the cancelled task to leave the queue", || {
        sacct(&job).iter().any(|(id, st)| id == &format!("{job}_1") && st == "CANCELLED")
    });

    // The driver again: waits on tasks 0 and 2 where they are, resubmits only task 1.
    let out = ok(gsl().args(args).output().unwrap());
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains(&format!("job {job}_1 ended CANCELLED")), "{log}");
    let last: Value = serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    let subs = &last["submissions"];
    assert_eq!(subs["0"].as_array().unwrap().len(), 1, "{subs}");
    assert_eq!(subs["2"].as_array().unwrap().len(), 1, "{subs}");
    assert_eq!(subs["1"].as_array().unwrap().len(), 2, "{subs}");
    let states = sacct(&job);
    for i in [0, 2] {
        assert!(states.contains(&(format!("{job}_{i}"), "COMPLETED".into())), "{states:?}");
    }
    let retry = subs["1"][1].as_str().unwrap();
    assert_eq!(sacct(retry), vec![(format!("{retry}_1"), "COMPLETED".to_string())]);
    assert!(run.join(format!("phases/specialist-1/slurm-{retry}_1.out")).exists());

    // The same result as the local executor, file for file.
    let (a, b) = (result_files(&local), result_files(&run));
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between the local and the Slurm executor");
    }
}

#[test]
fn slurm_bad_input_is_a_clear_error_and_the_run_stays_resumable() {
    require_slurm();
    let dir = tempfile::tempdir_in(std::env::temp_dir()).unwrap();
    let d = dir.path();
    // sbatch missing from PATH.
    let cfg = config(d, true, "");
    let out = gsl()
        .args(["run", "--config", p(&cfg), "--run-dir", p(&d.join("a")), "--executor", "slurm", "--quiet"])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(e.contains("`sbatch`") && e.contains("not on PATH"), "{e}");
    // A partition that does not exist.
    let cfg = config(d, true, "partition = \"no-such-partition\"\n");
    let out = gsl()
        .args(["run", "--config", p(&cfg), "--run-dir", p(&d.join("b")), "--executor", "slurm", "--quiet"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(e.contains("sbatch refused") && e.to_lowercase().contains("partition"), "{e}");
    // A task that fails every retry: the error names the task, its log and the Slurm state.
    let cfg = config(d, true, "max_retries = 1\ngsl = \"/bin/false\"\n");
    let run = d.join("c");
    let out = gsl()
        .args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--executor", "slurm", "--quiet"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("specialist-") && e.contains("FAILED") && e.contains("slurm-") && e.contains(".out"),
        "{e}"
    );
    assert!(e.contains("2 attempts"), "{e}");
    // Resumable: the same directory with a working gsl finishes the specialists.
    let out = gsl().args(["run", "--run-dir", p(&run), "--executor", "local", "--quiet"]).output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!e.contains("specialist-0 failed"), "{e}");
    assert!(run.join("phases/specialist-0/DONE").exists(), "{e}");
}
