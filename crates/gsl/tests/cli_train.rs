//! `gsl train` and `gsl eval` as a user runs them: resume is exact, bad input is a clear error.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn gsl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gsl")).args(args).output().expect("run gsl")
}

mod common;
use common::{err, ok, p};

const TINY: &str =
    "[ppo]\nnum_envs = 2\nsteps_per_collect = 400\nminibatch_size = 200\nepochs = 2\nhidden = [32, 32]\n";

#[test]
fn resume_continues_exactly_as_if_never_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let c = p(&cfg);
    ok(gsl(&["train", "--env", "pendulum", "--config", c, "--steps", "800", "--out", p(&a), "--quiet"]));
    ok(gsl(&["train", "--env", "pendulum", "--steps", "2000", "--out", p(&a), "--resume", "--quiet"]));
    let out =
        ok(gsl(&["train", "--env", "pendulum", "--config", c, "--steps", "2000", "--out", p(&b), "--json"]));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 2000);
    // The summary's return is the last update's, as metrics.csv has it.
    let csv = std::fs::read_to_string(b.join("metrics.csv")).unwrap();
    let last: f64 = csv.lines().last().unwrap().split(',').nth(3).unwrap().parse().unwrap();
    assert_eq!(v["mean_return"].as_f64().unwrap(), last);
    assert_eq!(
        std::fs::read(a.join("checkpoint.safetensors")).unwrap(),
        std::fs::read(b.join("checkpoint.safetensors")).unwrap()
    );
    let rows = |d: &Path| -> Vec<String> {
        std::fs::read_to_string(d.join("metrics.csv"))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    assert_eq!(rows(&a), rows(&b), "metrics differ (ignoring samples/s)");
    assert_eq!(rows(&a).len(), 1 + 5);
}

#[test]
fn faucet_train_then_eval_gives_a_per_variation_table() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = dir.path().join("run");
    let out = ok(gsl(&[
        "train",
        "--env",
        "faucet",
        "--variations",
        "0,3",
        "--config",
        p(&cfg),
        "--steps",
        "800",
        "--out",
        p(&run),
        "--json",
    ]));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 800);
    assert!(v["success_rate"].is_number());
    let out =
        ok(gsl(&["eval", "--checkpoint", p(&run), "--variations", "0,3,7", "--episodes", "2", "--json"]));
    let t: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = t.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2]["id"], "faucet-0007");
    assert!(rows
        .iter()
        .all(|r| (0.0..=1.0).contains(&r["success_rate"].as_f64().unwrap()) && r["episodes"] == 2));
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    err(
        gsl(&["eval", "--checkpoint", p(&d.join("nothing")), "--episodes", "1"]),
        &["checkpoint.safetensors", "no checkpoint"],
    );
    std::fs::write(d.join("bad.toml"), "[ppo]\nlearnin_rate = 0.1\n").unwrap();
    err(
        gsl(&["train", "--env", "pendulum", "--config", p(&d.join("bad.toml")), "--out", p(&d.join("x"))]),
        &["bad.toml", "unknown field `learnin_rate`"],
    );
    std::fs::write(d.join("bad2.toml"), "[ppo]\nepochs = 0\n").unwrap();
    err(
        gsl(&["train", "--env", "pendulum", "--config", p(&d.join("bad2.toml")), "--out", p(&d.join("x"))]),
        &["[ppo] epochs = 0 must be between 1 and 10,000"],
    );
    err(
        gsl(&["train", "--env", "pendulum", "--out", p(&d.join("none")), "--resume"]),
        &["--resume: no run in"],
    );
    err(
        gsl(&["train", "--env", "faucet", "--variations", "0,99", "--out", p(&d.join("y"))]),
        &["--variations: 99 does not exist"],
    );
    // A Pendulum checkpoint resumed on the faucet task: wrong observation and action sizes.
    std::fs::write(d.join("tiny.toml"), TINY).unwrap();
    let run = d.join("pend");
    ok(gsl(&[
        "train",
        "--env",
        "pendulum",
        "--config",
        p(&d.join("tiny.toml")),
        "--steps",
        "400",
        "--out",
        p(&run),
        "--quiet",
    ]));
    err(
        gsl(&["train", "--env", "faucet", "--out", p(&run), "--resume", "--steps", "800"]),
        &["observations of size 3", "40 and 7"],
    );
    // A corrupt tensor file, and a run resumed with a different config.
    let good = std::fs::read(run.join("checkpoint.safetensors")).unwrap();
    std::fs::write(run.join("checkpoint.safetensors"), &good[..good.len() / 2]).unwrap();
    err(
        gsl(&["train", "--env", "pendulum", "--out", p(&run), "--resume", "--steps", "800"]),
        &["checkpoint.safetensors", "corrupt"],
    );
    std::fs::write(run.join("checkpoint.safetensors"), &good).unwrap();
    std::fs::write(
        d.join("other.toml"),
        "[ppo]\nnum_envs = 2\nsteps_per_collect = 400\nminibatch_size = 100\nepochs = 2\nhidden = [32, 32]\n",
    )
    .unwrap();
    err(
        gsl(&[
            "train",
            "--env",
            "pendulum",
            "--config",
            p(&d.join("other.toml")),
            "--out",
            p(&run),
            "--resume",
        ]),
        &["made by another config"],
    );
    // The run's config.toml edited by hand after the checkpoint: the resume trains on with the
    // run's config, so the checkpoint made by the old one is refused, naming the setting.
    let saved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let edited = saved.replace("learning_rate = 0.0003", "learning_rate = 0.001");
    assert_ne!(edited, saved, "the saved config has the default learning rate:\n{saved}");
    std::fs::write(run.join("config.toml"), edited).unwrap();
    err(
        gsl(&["train", "--env", "pendulum", "--out", p(&run), "--resume", "--steps", "800"]),
        &["checkpoint was trained with learning_rate = 0.0003", "learning_rate = 0.001"],
    );
    std::fs::write(run.join("config.toml"), saved).unwrap();
    // Training into a directory that already holds a run without --resume.
    err(gsl(&["train", "--env", "pendulum", "--out", p(&run)]), &["already holds a run"]);
}
