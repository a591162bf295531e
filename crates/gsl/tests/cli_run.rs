//! `gsl run` and `gsl report` as a user runs them: a tiny config goes through every phase; a
//! run killed with SIGKILL at several points and resumed ends exactly where an uninterrupted
//! one does; bad configs and damaged run directories are clear errors.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::{err, gsl, ok, p, result_files, TINY};

fn tiny_config(dir: &Path) -> PathBuf {
    let c = dir.join("tiny.toml");
    std::fs::write(&c, TINY).unwrap();
    c
}

fn run_args<'a>(cfg: &'a Path, run: &'a Path) -> Vec<&'a str> {
    vec!["run", "--config", p(cfg), "--run-dir", p(run), "--jobs", "2", "--quiet"]
}

const PHASES: [&str; 8] =
    ["generalist", "eval", "partition", "specialist-0", "specialist-1", "demos", "finetune", "final-eval"];

#[test]
fn tiny_run_goes_through_every_phase_and_reports_it() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, run) = (tiny_config(dir.path()), dir.path().join("run"));
    let mut args = run_args(&cfg, &run);
    args.push("--json");
    let out = ok(gsl().args(&args).output().unwrap());
    let s: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["selected"], 4);
    assert_eq!(s["group_sizes"], serde_json::json!([2, 2]));
    assert_eq!(s["generalist"]["count"], 4);
    assert!(s["demo_episodes"].as_u64().unwrap() >= 1);
    for ph in PHASES {
        assert!(run.join("phases").join(ph).join("DONE").exists(), "{ph} not done");
    }
    // The resolved config holds every default, and reads back as the same run.
    let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    for key in [
        "[generalist]",
        "plateau_window",
        "[finetune.dapg]",
        "lambda1",
        "[executor]",
        "target_fraction = 0.05",
    ] {
        assert!(resolved.contains(key), "config.toml lacks {key}");
    }
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    for part in ["Table 1", "Table 2", "| group |", "Demonstrations", "Per variation", "learning_curves.png"]
    {
        assert!(report.contains(part), "report lacks {part}");
    }
    for png in ["learning_curves.png", "success_per_variation.png", "feature_plane.png", "groups_gallery.png"]
    {
        let b = std::fs::read(run.join(png)).unwrap();
        assert_eq!(&b[1..4], b"PNG", "{png}");
    }
    // A finished run re-run does nothing new and reports the same numbers.
    let before = result_files(&run);
    let again = ok(gsl().args(&args).output().unwrap());
    assert_eq!(serde_json::from_slice::<Value>(&again.stdout).unwrap(), s);
    assert_eq!(result_files(&run), before);
}

/// Starts `gsl run`, waits until `ready` holds for the run directory, and kills it (SIGKILL).
fn kill_when(args: &[&str], run: &Path, ready: impl Fn(&Path) -> bool) {
    let mut child = gsl().args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while !ready(run) {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before the kill point");
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "kill point never reached");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

fn metrics_rows(run: &Path, phase: &str) -> usize {
    std::fs::read_to_string(run.join("phases").join(phase).join("metrics.csv"))
        .map_or(0, |m| m.lines().count().saturating_sub(1))
}

#[test]
fn a_run_killed_anywhere_resumes_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny_config(dir.path());
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(gsl().args(run_args(&cfg, &a)).output().unwrap());
    let args = run_args(&cfg, &b);
    // Mid-generalist, mid-specialist, and in the fine-tune.
    kill_when(&args, &b, |r| metrics_rows(r, "generalist") >= 5);
    // The report works on a run in progress.
    ok(gsl().args(["report", p(&b)]).output().unwrap());
    let report = std::fs::read_to_string(b.join("report.md")).unwrap();
    assert!(report.contains("| generalist | running (") && report.contains("| eval | pending |"), "{report}");
    assert!(b.join("learning_curves.png").exists());
    kill_when(&args, &b, |r| metrics_rows(r, "specialist-1") >= 1 || metrics_rows(r, "specialist-0") >= 1);
    kill_when(&args, &b, |r| r.join("phases/finetune/checkpoint.safetensors").exists());
    // Resumed without the config (the run directory has its own), from the fine-tune's last
    // checkpoint rather than from scratch.
    let last = ok(gsl().args(["run", "--run-dir", p(&b), "--jobs", "2"]).output().unwrap());
    let log = String::from_utf8_lossy(&last.stderr);
    assert!(log.contains("finetune: resuming at step") && !log.contains("generalist  "), "{log}");
    let (ra, rb) = (result_files(&a), result_files(&b));
    assert_eq!(ra.iter().map(|f| &f.0).collect::<Vec<_>>(), rb.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in ra.iter().zip(&rb) {
        assert!(x == y, "{name} differs between the uninterrupted and the killed-and-resumed run");
    }
}

#[test]
fn bad_configs_and_damaged_runs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[specialist]\nstep = 10\n").unwrap();
    err(
        gsl().args(["run", "--config", p(&bad), "--run-dir", p(&d.join("x"))]).output().unwrap(),
        &["bad.toml", "unknown field `step`"],
    );
    assert!(!d.join("x").exists(), "a rejected config left a run directory");
    std::fs::write(&bad, "[partition]\nk = 0\n").unwrap();
    err(
        gsl().args(["run", "--config", p(&bad), "--run-dir", p(&d.join("x"))]).output().unwrap(),
        &["k must be at least 1"],
    );
    std::fs::write(&bad, "[partition]\nk = 5\n[suite]\nsize = 4\n[generalist]\nsteps = 8000\n[ppo]\nnum_envs = 4\nsteps_per_collect = 4000\nepochs = 1\n[eval]\nepisodes = 1\n").unwrap();
    err(
        gsl().args(["run", "--config", p(&bad), "--run-dir", p(&d.join("k")), "--quiet"]).output().unwrap(),
        &["k = 5 is more than the 2 variations", "below-median"],
    );
    assert!(!d.join("k").exists());
    // A missing features file, and one without a row for a selected variation.
    let cfg = tiny_config(d);
    let feats = d.join("feats.csv");
    std::fs::write(&feats, "id,a,b\nfaucet-0000,1,2\nfaucet-0001,2,1\n").unwrap();
    for (name, file, needle) in
        [("nofile", d.join("none.npy"), "none.npy"), ("norow", feats.clone(), "has no row for faucet-0002")]
    {
        let c = d.join(format!("{name}.toml"));
        let text = TINY
            .replace("points = 1000", &format!("points = 1000\nfeatures = \"{}\"", file.display()))
            .replace("steps = 30000", "steps = 2000");
        std::fs::write(&c, text).unwrap();
        err(
            gsl()
                .args(["run", "--config", p(&c), "--run-dir", p(&d.join(name)), "--quiet"])
                .output()
                .unwrap(),
            &[needle],
        );
        assert!(!d.join(name).join("phases/partition/DONE").exists());
    }
    // A run directory made by another config.
    let run = d.join("r");
    ok(gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]).output().unwrap());
    err(
        gsl().args(["run", "--preset", "quick", "--run-dir", p(&run)]).output().unwrap(),
        &["was made by another config"],
    );
    // A damaged finished phase names its file.
    std::fs::remove_file(run.join("phases/partition/partition.json")).unwrap();
    err(gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(), &["partition.json"]);
    err(gsl().args(["report", p(&d.join("nothing"))]).output().unwrap(), &["not a run directory"]);
}

#[test]
fn an_experiment_pairs_its_arms_within_each_seed_and_tabulates_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("exp.toml");
    // Phase 2 on the first seed's arms only: the tiny budget's second generalist may have no
    // deterministic success to take demos from.
    let text = TINY.replace("max_episodes = 10", "max_episodes = 40")
        + "[experiment]\narms = [\"random-2\", \"balanced-greedy-2\"]\none_seed_arms = [\"oracle-2\", \"continued-selected-2\"]\nseeds = 2\nfinetune_arms = [\"oracle-2\", \"continued-selected-2\"]\nfinetune_control = [\"oracle-2\"]\n";
    std::fs::write(&cfg, text).unwrap();
    let exp = dir.path().join("exp");
    let out = ok(gsl()
        .args(["experiment", "--config", p(&cfg), "--run-dir", p(&exp), "--quiet"])
        .output()
        .unwrap());
    let md = String::from_utf8_lossy(&out.stdout);
    assert!(md.contains("Table 2") && md.contains("Table 3") && md.contains("Paired differences"), "{md}");
    let seeds = exp.join("seeds");
    let gen = |s: u64| {
        std::fs::read(seeds.join(format!("seed-{s}/shared/phases/generalist/checkpoint.safetensors")))
            .unwrap()
    };
    assert!(gen(0) != gen(1), "the seeds share a generalist");
    for (arm, n) in [("random-2", 2), ("balanced-greedy-2", 2), ("oracle-2", 1), ("continued-selected-2", 1)]
    {
        for s in 0..n {
            let run = seeds.join(format!("seed-{s}/arms/{arm}"));
            let copied = std::fs::read(run.join("phases/generalist/checkpoint.safetensors")).unwrap();
            assert!(copied == gen(s), "{arm} seed {s} does not start from its seed's generalist");
            assert!(exp.join(format!("results/{arm}/seed-{s}.json")).exists(), "{arm} seed {s}");
        }
        assert!(
            !exp.join(format!("results/{arm}/seed-{n}.json")).exists(),
            "{arm} ran more seeds than asked"
        );
    }
    // The continued generalist trains k x specialist steps and has no specialists.
    let cont = seeds.join("seed-0/arms/continued-selected-2/phases");
    assert!(cont.join("continued/DONE").exists() && !cont.join("specialist-0").exists());
    assert!(
        !seeds.join("seed-0/arms/random-2/phases/finetune").exists(),
        "random-2 was not asked to fine-tune"
    );
    // The oracle's groups are families: faucets of one family share a group.
    let part: Value = serde_json::from_slice(
        &std::fs::read(seeds.join("seed-0/arms/oracle-2/phases/partition/partition.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(part["method"], "oracle");
    // The tiny suite: two two-knob faucets (0 and 2), a lever and a rotating spout; k = 2 merges
    // the two single ones.
    assert_eq!(part["groups"], serde_json::json!([[0, 2], [1, 3]]));
    // The control fine-tunes with the demo term off, from the same specialists.
    let ctl = seeds.join("seed-0/arms/oracle-2.ppo-finetune");
    assert!(std::fs::read_to_string(ctl.join("config.toml")).unwrap().contains("lambda0 = 0.0"));
    assert_eq!(
        std::fs::read(ctl.join("phases/demos/demos.safetensors")).unwrap(),
        std::fs::read(seeds.join("seed-0/arms/oracle-2/phases/demos/demos.safetensors")).unwrap()
    );
    let results: Value =
        serde_json::from_slice(&std::fs::read(exp.join("experiment.json")).unwrap()).unwrap();
    assert_eq!(results["records"].as_array().unwrap().len(), 2 + 2 + 1 + 1 + 1);
    assert_eq!(results["generalists"].as_array().unwrap().len(), 2);
    let pcd =
        results["differences"].as_array().unwrap().iter().find(|d| d["name"] == "PCD-2 − random-2").unwrap();
    assert_eq!(pcd["deterministic"]["cells"], 8, "2 seeds x 4 selected faucets, paired");
    assert!(exp.join("experiment.png").exists());
    // Re-running finds everything done and writes the same tables; so does --tables-from on a
    // copy of the results folder alone.
    let table = std::fs::read_to_string(exp.join("experiment.md")).unwrap();
    assert!(md.contains(&table));
    ok(gsl().args(["experiment", "--run-dir", p(&exp), "--quiet"]).output().unwrap());
    assert_eq!(std::fs::read_to_string(exp.join("experiment.md")).unwrap(), table);
    let copy = dir.path().join("committed");
    copy_tree(&exp.join("results"), &copy);
    ok(gsl().args(["experiment", "--tables-from", p(&copy)]).output().unwrap());
    assert_eq!(std::fs::read_to_string(copy.join("experiment.md")).unwrap(), table);
    // Committed records restored into a fresh directory: every arm is done, nothing trains.
    let restored = dir.path().join("restored");
    copy_tree(&exp.join("results"), &restored.join("results"));
    ok(gsl()
        .args(["experiment", "--config", p(&cfg), "--run-dir", p(&restored), "--quiet"])
        .output()
        .unwrap());
    assert_eq!(std::fs::read_to_string(restored.join("experiment.md")).unwrap(), table);
    assert!(
        !restored.join("seeds/seed-1/shared/phases/generalist").exists(),
        "a finished seed trained again"
    );
    // Everything restored but the control's record, as when an experiment spread over sessions
    // lost its run directory: the control trains its arm's phases before phase 2 again and
    // comes out as it did beside them.
    let partial = dir.path().join("partial");
    copy_tree(&exp.join("results"), &partial.join("results"));
    let ctl_record = "results/oracle-2.ppo-finetune/seed-0.json";
    std::fs::remove_file(partial.join(ctl_record)).unwrap();
    ok(gsl()
        .args(["experiment", "--config", p(&cfg), "--run-dir", p(&partial), "--quiet"])
        .output()
        .unwrap());
    let without_wall = |path: PathBuf| {
        let mut v: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
        // The checksum covers the wall time too.
        let rec = v.as_object_mut().unwrap();
        rec.remove("wall_s").expect("records keep their wall time");
        rec.remove("crc32").expect("records carry a checksum");
        v
    };
    assert_eq!(without_wall(partial.join(ctl_record)), without_wall(exp.join(ctl_record)));
    // A finished run's generalist adopted instead of trained (here seed 0's own run directory):
    // the experiment on it gives the same records as the one that trained it.
    let one = edited(
        &cfg,
        "one.toml",
        "one_seed_arms = [\"oracle-2\", \"continued-selected-2\"]\nseeds = 2",
        "one_seed_arms = []\nseeds = 1",
    );
    let source = seeds.join("seed-0/shared");
    let adopted = dir.path().join("adopted");
    let adopt = |cfg: &Path, from: &Path, run: &Path| {
        gsl()
            .args([
                "experiment",
                "--config",
                p(cfg),
                "--generalist-from",
                p(from),
                "--run-dir",
                p(run),
                "--quiet",
            ])
            .output()
            .unwrap()
    };
    // A file only the source has: seen in the experiment, its generalist was copied, not trained.
    std::fs::write(source.join("phases/generalist/from-the-source"), "").unwrap();
    ok(adopt(&one, &source, &adopted));
    assert!(adopted.join("seeds/seed-0/shared/phases/generalist/from-the-source").exists());
    assert_eq!(
        std::fs::read(adopted.join("seeds/seed-0/shared/phases/generalist/checkpoint.safetensors")).unwrap(),
        gen(0)
    );
    for record in ["results/generalist/seed-0.json", "results/random-2/seed-0.json"] {
        assert_eq!(without_wall(adopted.join(record)), without_wall(exp.join(record)), "{record}");
    }
    assert!(!adopted.join("results/random-2/seed-1.json").exists());
    ok(adopt(&one, &source, &adopted));
    // Killed mid-copy: the phases' folder made, a half copy beside it; the next invocation
    // finishes the copy.
    let shared_phases = adopted.join("seeds/seed-0/shared/phases");
    for ph in ["generalist", "eval"] {
        std::fs::remove_dir_all(shared_phases.join(ph)).unwrap();
    }
    std::fs::create_dir_all(shared_phases.join("generalist.copying")).unwrap();
    ok(adopt(&one, &source, &adopted));
    assert_eq!(std::fs::read(shared_phases.join("generalist/checkpoint.safetensors")).unwrap(), gen(0));
    assert!(shared_phases.join("eval/DONE").exists());
    // What follows the evaluation may differ: longer specialists on the same generalist.
    let longer = edited(&one, "longer.toml", "[specialist]\nsteps = 6000", "[specialist]\nsteps = 7000");
    let adopted_longer = dir.path().join("adopted-longer");
    ok(adopt(&longer, &source, &adopted_longer));
    let record = "results/generalist/seed-0.json";
    assert_eq!(without_wall(adopted_longer.join(record)), without_wall(exp.join(record)));
    let arm: Value =
        serde_json::from_slice(&std::fs::read(adopted_longer.join("results/random-2/seed-0.json")).unwrap())
            .unwrap();
    assert_eq!(arm["steps_each"], 7000);
    // What cannot be adopted is refused before anything is written.
    let unfinished = dir.path().join("unfinished");
    copy_tree(&source, &unfinished);
    std::fs::remove_file(unfinished.join("phases/eval/DONE")).unwrap();
    let other_gen =
        edited(&one, "other-generalist.toml", "[generalist]\nsteps = 30000", "[generalist]\nsteps = 34000");
    for (cfg, from, says) in [
        (&one, dir.path(), "not a gsl run directory"),
        (&one, unfinished.as_path(), "eval phase is not finished"),
        (&other_gen, source.as_path(), "another config"),
    ] {
        let fresh = dir.path().join("refused");
        err(adopt(cfg, from, &fresh), &["--generalist-from", says]);
        assert!(!fresh.join("seeds").exists(), "{says}: wrote a seed");
    }
    // A first seed that already has a generalist keeps it: offered another one (seed 0's run
    // with seed 1's checkpoint), the experiment refuses.
    let doctored = dir.path().join("doctored");
    copy_tree(&source, &doctored);
    std::fs::write(doctored.join("phases/generalist/checkpoint.safetensors"), gen(1)).unwrap();
    err(adopt(&one, &doctored, &exp), &["already has another generalist"]);
    // The arm lists may grow between invocations: an arm added to the config runs on the
    // seed's existing generalist, and a resume without --config keeps the longer list.
    let more = edited(
        &cfg,
        "more.toml",
        "\"continued-selected-2\"]\nseeds",
        "\"continued-selected-2\", \"random-3\"]\nseeds",
    );
    let before = gen(0);
    ok(gsl().args(["experiment", "--config", p(&more), "--run-dir", p(&exp), "--quiet"]).output().unwrap());
    assert!(exp.join("results/random-3/seed-0.json").exists(), "the added arm did not run");
    assert!(!exp.join("results/random-3/seed-1.json").exists());
    assert_eq!(gen(0), before, "the generalist trained again");
    let out = ok(gsl().args(["experiment", "--run-dir", p(&exp), "--quiet"]).output().unwrap());
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("| random-3 | 1 |"),
        "the resume forgot the added arm"
    );
    // Records of another config are refused.
    let other = edited(&cfg, "other.toml", "[specialist]\nsteps = 6000", "[specialist]\nsteps = 7000");
    let mixed = dir.path().join("mixed");
    copy_tree(&exp.join("results"), &mixed.join("results"));
    err(
        gsl()
            .args(["experiment", "--config", p(&other), "--run-dir", p(&mixed), "--quiet"])
            .output()
            .unwrap(),
        &["holds the records of another config"],
    );
    // An edited result file is refused, naming it.
    let f = copy.join("random-2/seed-1.json");
    std::fs::write(&f, std::fs::read_to_string(&f).unwrap().replace("\"seed\": 1", "\"seed\": 7")).unwrap();
    err(gsl().args(["experiment", "--tables-from", p(&copy)]).output().unwrap(), &["seed-1.json"]);
    err(
        gsl().args(["experiment", "--tables-from", p(dir.path())]).output().unwrap(),
        &["not an experiment's results folder"],
    );
}

/// A copy of the config `from`, beside it, named `name`, with `old` replaced by `new` (which
/// must be there).
fn edited(from: &Path, name: &str, old: &str, new: &str) -> PathBuf {
    let text = std::fs::read_to_string(from).unwrap();
    assert!(text.contains(old), "{} has no {old:?}", from.display());
    let to = from.with_file_name(name);
    std::fs::write(&to, text.replace(old, new)).unwrap();
    to
}

fn copy_tree(from: &Path, to: &Path) {
    for e in walk(from) {
        let rel = e.strip_prefix(from).unwrap();
        std::fs::create_dir_all(to.join(rel).parent().unwrap()).unwrap();
        std::fs::copy(&e, to.join(rel)).unwrap();
    }
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The hand-written PartNet-Mobility-style folders (two faucets) of the env crate's tests.
fn partnet_fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../gsl-env/tests/fixtures/partnet-style")
}

#[test]
fn a_run_on_real_style_object_folders_goes_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = partnet_fixture();
    let cfg = dir.path().join("objects.toml");
    let tiny = TINY.replace("[suite]\nsize = 4", &format!("[suite]\nobjects = {:?}", p(&fixture)));
    std::fs::write(&cfg, &tiny).unwrap();
    let run = dir.path().join("run");
    ok(gsl().args(run_args(&cfg, &run)).output().unwrap());
    let summary: Value = serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        (summary["selected"].as_u64(), summary["generalist"]["count"].as_u64()),
        (Some(2), Some(2)),
        "{summary}"
    );
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.contains("8001") && report.contains("8002"), "{report}");

    // Two objects cannot feed three specialists: said before anything is written.
    std::fs::write(&cfg, tiny.replace("k = 2", "k = 3")).unwrap();
    let run2 = dir.path().join("run2");
    err(gsl().args(run_args(&cfg, &run2)).output().unwrap(), &["has 2 objects", "k = 3"]);
    assert!(!run2.exists());
}
