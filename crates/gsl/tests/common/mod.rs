//! What the pipeline's integration tests share: running gsl, and a tiny run config.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

pub fn gsl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gsl"))
}

pub fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

pub fn ok(out: Output) -> Output {
    assert!(out.status.success(), "gsl failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// A failure with exit code 2 whose message mentions every needle.
pub fn err(out: Output, needles: &[&str]) {
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {e}");
    for n in needles {
        assert!(e.contains(n), "{e:?} should mention {n:?}");
    }
}

/// Every phase with a few thousand steps on 4 faucets; an easy target (5% of the joint range)
/// so that some episodes succeed and the demo phase has something to collect. The fingertip
/// task: the pipeline's mechanics do not depend on the agent, and it is 5x cheaper than the
/// Panda (which `cli_run` runs once on its own).
pub const TINY: &str = r#"
[task]
agent = "fingertip"
target_fraction = 0.05
[suite]
size = 4
[ppo]
num_envs = 4
steps_per_collect = 2000
minibatch_size = 200
epochs = 10
[generalist]
steps = 30000
[eval]
episodes = 5
[partition]
selection = "all"
k = 2
points = 1000
[specialist]
steps = 6000
[demos]
per_variation = 2
max_episodes = 10
[finetune]
steps = 6000
[final_eval]
episodes = 5
"#;

/// The files whose bytes define a run's result, phase by phase (metrics.csv holds timings, so
/// only its learning columns count).
pub fn result_files(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut phases: Vec<_> = std::fs::read_dir(run.join("phases"))
        .unwrap()
        .filter_map(|e| {
            e.ok().filter(|e| e.path().is_dir()).map(|e| e.file_name().to_string_lossy().to_string())
        })
        .collect();
    phases.sort();
    let mut out = Vec::new();
    for ph in phases {
        let d = run.join("phases").join(&ph);
        for f in
            ["checkpoint.safetensors", "table.json", "partition.json", "result.json", "demos.safetensors"]
        {
            if let Ok(b) = std::fs::read(d.join(f)) {
                out.push((format!("{ph}/{f}"), b));
            }
        }
        if let Ok(m) = std::fs::read_to_string(d.join("metrics.csv")) {
            let learning: String =
                m.lines().map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n").collect();
            out.push((format!("{ph}/metrics.csv"), learning.into_bytes()));
        }
    }
    out
}
