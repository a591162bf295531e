//! Hostile and careless input: every case is a clear error with a non-zero exit, never a panic
//! (exit 101) or an abort, and nothing is left behind.

mod common;
use common::{err, gsl, p};

/// Config values that used to be accepted and fail only hours later (or panic): each is refused
/// when the config is read, naming the key, and no run directory is created.
#[test]
fn bad_config_values_fail_at_once_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[ppo]\nclip_coef = -1", "clip_coef"),
        ("[ppo]\nobs_clip = nan", "obs_clip"),
        ("[ppo]\ntarget_kl = nan", "target_kl"),
        ("[ppo]\nmax_grad_norm = nan", "max_grad_norm"),
        ("[ppo]\nminibatch_size = 100000", "minibatch_size = 100000 is larger than steps_per_collect"),
        ("[ppo]\nhidden = [1000000, 1000000]", "hidden"),
        ("[task]\ncontrol_hz = 0", "control_hz"),
        ("[task]\ncontrol_hz = nan", "control_hz"),
        ("[task]\nsubsteps = 0", "substeps"),
        ("[task]\nsolver_iterations = 0", "solver_iterations = 0 must be between 1 and 64"),
        ("[task]\npgs_iterations = 65", "pgs_iterations = 65 must be between 1 and 64"),
        ("[task]\nmax_steps = 0", "max_steps"),
        ("[task]\naction_scale = nan", "action_scale"),
        ("[task]\ntarget_fraction = 2", "target_fraction"),
        ("[finetune.dapg]\nlambda0 = nan", "lambda0"),
        ("[partition]\npca_dims = 100000", "pca_dims"),
        ("[partition]\nn_init = 18446744073709551615", "n_init"),
        ("[partition]\npoints = 18446744073709551615", "points"),
        ("[suite]\nsize = 18446744073709551615", "size = 18446744073709551615"),
        ("[suite]\nsize = 100000", "[suite] size"),
        ("[eval]\nepisodes = 0", "[eval] episodes"),
        ("[partition]\nselection = \"all\"\nk = 30\n[suite]\nsize = 20", "k = 30"),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let cfg = dir.path().join(format!("c{i}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let run = dir.path().join(format!("run{i}"));
        err(gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run)]).output().unwrap(), &[needle]);
        assert!(!run.exists(), "{text}: a run directory was created");
    }
}

#[test]
fn huge_sizes_on_the_command_line_are_errors_not_aborts() {
    err(gsl().args(["env", "rollout", "faucet-0000", "--episodes", "0"]).output().unwrap(), &["--episodes"]);
    err(
        gsl().args(["env", "--suite-size", "18446744073709551615", "list"]).output().unwrap(),
        &["between 1 and 10000"],
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.npy");
    err(
        gsl()
            .args([
                "features",
                "--suite",
                "faucet",
                "--suite-size",
                "2",
                "--points",
                "18446744073709551615",
                "--out",
                p(&out),
            ])
            .output()
            .unwrap(),
        &["--points"],
    );
    assert!(!out.exists());
    let csv = dir.path().join("f.csv");
    std::fs::write(&csv, "1,2\n3,4\n5,6\n").unwrap();
    err(
        gsl()
            .args(["partition", "--features", p(&csv), "--k", "2", "--n-init", "18446744073709551615"])
            .output()
            .unwrap(),
        &["n_init", "at most"],
    );
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_stdout_is_a_clear_failure_not_a_panic() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = gsl().args(["run", "--print-config"]).stdout(full).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot write to stdout"));
}

use gsl_pointcloud::npy::with_header as npy;

#[test]
fn malformed_npy_and_ply_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let f = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let six: Vec<u8> = (0..6).flat_map(|v| (v as f32).to_le_bytes()).collect();
    for (header, needle) in [
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 8), }", "too large"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4611686018427387904), }", "too large"),
        ("{'descr': '<f4', 'fortran_order': True, 'shape': (3, 2), }", "Fortran"),
        ("{'descr': '<f8', 'fortran_order': False, 'shape': (3, 2), }", "needs 48 bytes"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }", "needs 16 bytes"),
    ] {
        let path = f("feats.npy", &npy(header, &six));
        err(gsl().args(["partition", "--features", p(&path), "--k", "2"]).output().unwrap(), &[needle]);
    }
    // A PLY whose face names a vertex it does not have: an error, not a cloud of its vertices.
    let objs = dir.path().join("objs");
    std::fs::create_dir_all(&objs).unwrap();
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
    std::fs::write(objs.join("bad.ply"), ply).unwrap();
    let out = dir.path().join("out.npy");
    err(
        gsl().args(["features", "--objects", p(&objs), "--out", p(&out)]).output().unwrap(),
        &["bad.ply", "vertex 7"],
    );
    std::fs::write(objs.join("bad.ply"), ply.replace("3 0 1 7", "3 0 1 -1")).unwrap();
    err(
        gsl().args(["features", "--objects", p(&objs), "--out", p(&out)]).output().unwrap(),
        &["bad.ply", "negative vertex index"],
    );
    assert!(!out.exists());
}

#[test]
fn identical_features_still_make_k_groups() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("same.csv");
    std::fs::write(&csv, "1,1\n1,1\n1,1\n1,1\n").unwrap();
    let o = gsl()
        .args(["partition", "--features", p(&csv), "--k", "2", "--method", "kmeans", "--no-normalize"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    assert!(groups.iter().all(|g| !g.as_array().unwrap().is_empty()), "{v}");
}

/// `objects/thing/`: a base (`base` geometry) and a handle link named `handle` (`handle`
/// geometry) on one revolute hinge.
fn one_hinge_object(objects: &std::path::Path, handle: &str, base: &str, handle_geometry: &str) {
    let thing = objects.join("thing");
    std::fs::create_dir_all(thing.join("textured_objs")).unwrap();
    let urdf = format!(
        r#"<robot name="thing">
  <link name="base">{base}</link>
  <link name="{handle}">{handle_geometry}</link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="{handle}"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5"/></joint>
</robot>"#
    );
    std::fs::write(thing.join("mobility.urdf"), urdf).unwrap();
}

/// `gsl run --config cfg --run-dir run --quiet` started in the background, its output dropped.
fn start_run(cfg: &std::path::Path, run: &std::path::Path) -> std::process::Child {
    gsl()
        .args(["run", "--config", p(cfg), "--run-dir", p(run), "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

/// Starts `cmd` (a `gsl run` on `run`) and kills it once its generalist has logged `updates`.
fn kill_after_updates(cmd: &mut std::process::Command, run: &std::path::Path, updates: usize) {
    let mut child =
        cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let metrics = run.join("phases/generalist/metrics.csv");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&metrics).map_or(0, |t| t.lines().count()) <= updates
        && t0.elapsed().as_secs() < 120
    {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

fn tiny(dir: &std::path::Path) -> std::path::PathBuf {
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, common::TINY).unwrap();
    cfg
}

#[test]
fn one_driver_per_run_directory_and_the_lock_dies_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, run) = (tiny(dir.path()), dir.path().join("run"));
    let mut first = start_run(&cfg, &run);
    let t0 = std::time::Instant::now();
    while !run.join("phases").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let second = gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap();
    err(second, &["is in use", &first.id().to_string()]);
    first.kill().unwrap();
    first.wait().unwrap();
    // Killed: the lock went with it; the run resumes.
    let o = gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_run_directory_without_its_config_or_with_an_edited_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, run) = (tiny(dir.path()), dir.path().join("run"));
    let o = gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let config = run.join("config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, text.replace("seed = 0", "seed = 7")).unwrap();
    err(gsl().args(["run", "--run-dir", p(&run)]).output().unwrap(), &["config.toml was changed"]);
    std::fs::remove_file(&config).unwrap();
    err(gsl().args(["run", "--run-dir", p(&run)]).output().unwrap(), &["config.toml is missing"]);
    // A `gsl train` output is not a run directory; nor is some other folder.
    let train = dir.path().join("train");
    std::fs::create_dir_all(&train).unwrap();
    std::fs::write(train.join("checkpoint.safetensors"), b"x").unwrap();
    err(gsl().args(["run", "--run-dir", p(&train)]).output().unwrap(), &["`gsl train` output"]);
    let other = dir.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), b"mine").unwrap();
    err(gsl().args(["run", "--run-dir", p(&other)]).output().unwrap(), &["not a gsl run directory"]);
    assert_eq!(std::fs::read(other.join("notes.txt")).unwrap(), b"mine");
}

#[test]
fn outputs_are_never_written_over_what_they_should_not_replace() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A user's object whose link names climb out of the folder.
    let objects = d.join("objs");
    one_hinge_object(
        &objects,
        "../../../escaped",
        r#"<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>"#,
        r#"<visual><geometry><box size="0.02 0.05 0.02"/></geometry></visual>"#,
    );
    let out = d.join("export");
    let o = gsl().args(["env", "--objects", p(&objects), "export", "--out", p(&out)]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.join("escaped.obj").exists() && !out.join("escaped.obj").exists());
    let written: Vec<_> =
        std::fs::read_dir(out.join("thing/textured_objs")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(written.len(), 2, "{written:?}");
    // Not again into a non-empty folder without --force, and never into the source.
    err(
        gsl().args(["env", "--objects", p(&objects), "export", "--out", p(&out)]).output().unwrap(),
        &["not empty", "--force"],
    );
    let o = gsl()
        .args(["env", "--objects", p(&objects), "export", "--out", p(&out), "--force"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    err(
        gsl()
            .args(["env", "--objects", p(&objects), "export", "--out", p(&objects), "--force"])
            .output()
            .unwrap(),
        &["source folder"],
    );
    err(
        gsl()
            .args(["env", "--objects", p(&objects), "export", "--out", p(&objects.join("sub")), "--force"])
            .output()
            .unwrap(),
        &["source folder"],
    );
    // Named outputs: an existing file needs --force; a device or a directory is never replaced.
    let feats = d.join("f.npy");
    std::fs::write(&feats, b"keep").unwrap();
    let args = |out: &str| {
        vec!["features", "--suite", "faucet", "--suite-size", "2", "--points", "300", "--out", out]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    err(gsl().args(args(p(&feats))).output().unwrap(), &["exists", "--force"]);
    assert_eq!(std::fs::read(&feats).unwrap(), b"keep");
    err(gsl().args(args("/dev/null")).arg("--force").output().unwrap(), &["not a regular file"]);
    err(gsl().args(args(p(d))).arg("--force").output().unwrap(), &["not a regular file"]);
    let o = gsl().args(args(p(&feats))).arg("--force").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&feats).unwrap().permissions().mode() & 0o777, 0o644);
    }
}

#[test]
fn a_damaged_checkpoint_is_detected_and_the_run_resumes_from_the_one_before() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    let run_args = |run: &std::path::Path| {
        vec!["run", "--config", p(&cfg), "--run-dir", p(run), "--jobs", "2", "--quiet"]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>()
    };
    let clean = dir.path().join("clean");
    common::ok(gsl().args(run_args(&clean)).output().unwrap());

    // Stop the generalist after a few updates, flip one bit of its newest weights, resume.
    let run = dir.path().join("run");
    kill_after_updates(gsl().args(run_args(&run)), &run, 4);
    let ckpt = run.join("phases/generalist/checkpoint.safetensors");
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let at = bytes.len() - 100;
    bytes[at] ^= 0x10;
    std::fs::write(&ckpt, &bytes).unwrap();
    let o = gsl().args(run_args(&run)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("checksum") && said.contains("the checkpoint before it"), "{said}");
    assert!(
        common::result_files(&clean) == common::result_files(&run),
        "results differ from an uninterrupted run"
    );

    // A damaged demo set is an error naming the file, not a different demo count.
    let demos = run.join("phases/demos/demos.safetensors");
    let mut bytes = std::fs::read(&demos).unwrap();
    let at = bytes.len() - 8;
    bytes[at] ^= 0x01;
    std::fs::write(&demos, &bytes).unwrap();
    std::fs::remove_file(run.join("phases/finetune/DONE")).ok();
    std::fs::remove_dir_all(run.join("phases/finetune")).ok();
    std::fs::remove_dir_all(run.join("phases/final-eval")).ok();
    err(gsl().args(run_args(&run)).output().unwrap(), &["demos.safetensors", "checksum"]);
}

#[test]
fn edited_result_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    let run = dir.path().join("run");
    common::ok(gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]).output().unwrap());
    let table = run.join("phases/eval/table.json");
    let part = run.join("phases/partition/partition.json");
    let (table_text, part_text) =
        (std::fs::read_to_string(&table).unwrap(), std::fs::read_to_string(&part).unwrap());
    let mut t: serde_json::Value = serde_json::from_str(&table_text).unwrap();
    t.as_object_mut().unwrap().remove("crc32").expect("a checksum line");
    // Out of the suite, then no rows at all.
    t["rows"][0]["variation"] = serde_json::json!(999);
    // Without its checksum line: refused as such.
    std::fs::write(&table, t.to_string()).unwrap();
    std::fs::remove_file(run.join("phases/partition/DONE")).unwrap();
    err(
        gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["table.json", "no checksum"],
    );
    std::fs::write(run.join("phases/partition/DONE"), b"").unwrap();
    // With a valid checksum, the content is checked.
    let checked = |v: &serde_json::Value| gsl::fsio::json_with_checksum(v).unwrap();
    std::fs::write(&table, checked(&t)).unwrap();
    std::fs::remove_file(run.join("phases/partition/DONE")).unwrap();
    err(
        gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["table.json", "outside the suite"],
    );
    let o = gsl().args(["report", p(&run)]).output().unwrap();
    assert!(o.status.code() != Some(101), "report panicked: {}", String::from_utf8_lossy(&o.stderr));
    t["rows"] = serde_json::json!([]);
    std::fs::write(&table, checked(&t)).unwrap();
    err(gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(), &["table.json", "no rows"]);
    // A change that leaves the content plausible (a success rate edited by hand) is caught by
    // the checksum every result file carries.
    assert!(table_text.starts_with("{\n  \"crc32\": \""), "{table_text}");
    let at = table_text.find("\"success_rate\": ").expect("a success rate") + "\"success_rate\": ".len();
    let digit = table_text.as_bytes()[at];
    let mut edited = table_text.clone().into_bytes();
    edited[at] = if digit == b'0' { b'1' } else { b'0' };
    std::fs::write(&table, edited).unwrap();
    err(
        gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["table.json", "checksum mismatch"],
    );
    std::fs::write(&table, &table_text).unwrap();
    std::fs::write(run.join("phases/partition/DONE"), b"").unwrap();
    // More groups than k.
    let mut pr: serde_json::Value = serde_json::from_str(&part_text).unwrap();
    pr.as_object_mut().unwrap().remove("crc32").expect("a checksum line");
    pr["groups"].as_array_mut().unwrap().push(serde_json::json!([0]));
    std::fs::write(&part, checked(&pr)).unwrap();
    std::fs::remove_file(run.join("phases/specialist-0/DONE")).unwrap();
    err(
        gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["partition.json", "groups"],
    );
    let o = gsl().args(["report", p(&run)]).output().unwrap();
    assert!(o.status.code() != Some(101), "report panicked: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_damaged_metrics_file_stops_the_resume_instead_of_losing_rows() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    let run = dir.path().join("run");
    kill_after_updates(gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]), &run, 4);
    let metrics = run.join("phases/generalist/metrics.csv");
    let text = std::fs::read_to_string(&metrics).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.remove(2);
    std::fs::write(&metrics, lines.join("\n") + "\n").unwrap();
    err(
        gsl().args(["run", "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["metrics.csv", "damaged at update 2"],
    );
}

#[test]
fn degenerate_collision_meshes_are_named_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    for (name, obj, needle) in [
        ("collinear", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "encloses no volume"),
        ("coincident", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "no extent"),
    ] {
        let objs = dir.path().join(name);
        one_hinge_object(
            &objs,
            "handle",
            r#"<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>"#,
            r#"<visual><geometry><mesh filename="textured_objs/h.obj"/></geometry></visual>"#,
        );
        std::fs::write(objs.join("thing/textured_objs/h.obj"), obj).unwrap();
        err(gsl().args(["env", "--objects", p(&objs), "list"]).output().unwrap(), &[needle]);
    }
}

/// Issue 38, round two: inputs that hung, read without bound, or reached outside `--objects`.
#[test]
fn fifos_endless_files_and_escaping_object_ids_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mkfifo = |path: &std::path::Path| {
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    };
    // --config as a FIFO (hung) and as a link to /dev/zero (read until out of memory).
    let fifo = dir.path().join("config.toml");
    mkfifo(&fifo);
    err(
        gsl().args(["run", "--config", p(&fifo), "--print-config"]).output().unwrap(),
        &["config.toml", "not a regular file"],
    );
    let zero = dir.path().join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    err(
        gsl().args(["run", "--config", p(&zero), "--print-config"]).output().unwrap(),
        &["zero.toml", "not a regular file"],
    );
    // info.json as a FIFO beside a loadable object: listed, not hung.
    let loadable = |folder: &std::path::Path| {
        one_hinge_object(
            folder,
            "handle",
            r#"<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>"#,
            r#"<visual><origin xyz="0 0 0.1"/><geometry><box size="0.05 0.02 0.02"/></geometry></visual><collision><origin xyz="0 0 0.1"/><geometry><box size="0.05 0.02 0.02"/></geometry></collision>"#,
        )
    };
    let objs = dir.path().join("objs");
    loadable(&objs);
    mkfifo(&objs.join("thing/info.json"));
    common::ok(gsl().args(["env", "--objects", p(&objs), "list"]).output().unwrap());
    // Metadata whose ids leave the objects folder.
    let outside = dir.path().join("outside");
    loadable(&outside);
    for id in ["../outside/thing".to_string(), outside.join("thing").display().to_string()] {
        let meta = dir.path().join("meta.json");
        std::fs::write(&meta, serde_json::json!({ id.clone(): {"scale": 1.0} }).to_string()).unwrap();
        err(
            gsl().args(["env", "--objects", p(&objs), "--objects-meta", p(&meta), "list"]).output().unwrap(),
            &["meta.json", "is not a folder name"],
        );
    }
}

/// Two drivers started at once on a new directory, 200 times: the one the lock turns away never
/// removes the directory or the lock from under the one that holds it, and a third start while
/// the holder runs is turned away too.
#[test]
fn racing_starts_leave_one_driver_and_its_directory() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    for i in 0..200 {
        let run = dir.path().join(format!("run-{i}"));
        let start = || {
            gsl()
                .args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (mut a, mut b) = (start(), start());
        // The loser exits at once; the winner trains (seconds).
        let t0 = std::time::Instant::now();
        let loser = loop {
            if a.try_wait().unwrap().is_some() {
                break Some(0);
            }
            if b.try_wait().unwrap().is_some() {
                break Some(1);
            }
            if t0.elapsed().as_secs() > 30 {
                break None;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        let (mut winner, lost) = match loser {
            Some(0) => (b, a),
            Some(_) => (a, b),
            None => panic!("pair {i}: neither start exited"),
        };
        let out = lost.wait_with_output().unwrap();
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && said.contains("is in use"), "pair {i}: {said}");
        assert!(run.join(".lock").exists(), "pair {i}: the loser removed the directory or its lock");
        let third =
            gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]).output().unwrap();
        assert!(
            String::from_utf8_lossy(&third.stderr).contains("is in use"),
            "pair {i}: a third driver started"
        );
        winner.kill().unwrap();
        winner.wait().unwrap();
    }
}

/// The directory a kill leaves while `config.toml` is first written (the lock and a temporary)
/// starts afresh; someone else's `config.toml` gets nothing written beside it; `gsl train`
/// refuses a run directory instead of writing over its config.
#[test]
fn half_made_and_foreign_directories_are_handled_without_damage() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    let half = dir.path().join("half");
    std::fs::create_dir(&half).unwrap();
    std::fs::write(half.join(".lock"), b"").unwrap();
    std::fs::write(half.join(".gsl-abc123.tmp"), b"[seed]").unwrap();
    let mut start = start_run(&cfg, &half);
    let t0 = std::time::Instant::now();
    while !half.join("gsl-run.json").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    start.kill().unwrap();
    start.wait().unwrap();
    assert!(half.join("config.toml").exists(), "the half-made directory did not start");
    assert!(!half.join(".gsl-abc123.tmp").exists(), "the old temporary is still there");
    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("config.toml"), b"[server]\nport = 80\n").unwrap();
    err(gsl().args(["run", "--run-dir", p(&foreign), "--quiet"]).output().unwrap(), &["config.toml"]);
    let names: Vec<_> = std::fs::read_dir(&foreign).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("config.toml")], "files were added");
    let run = dir.path().join("run");
    std::fs::create_dir(&run).unwrap();
    std::fs::write(run.join("gsl-run.json"), b"{}").unwrap();
    err(
        gsl().args(["train", "--env", "faucet", "--out", p(&run), "--steps", "100"]).output().unwrap(),
        &["not a `gsl train` output"],
    );
}

/// `[partition] features` naming a missing file fails at the start, not after the generalist,
/// and leaves no run directory behind.
#[test]
fn a_missing_feature_file_fails_before_the_first_phase() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("f.toml");
    std::fs::write(
        &cfg,
        common::TINY.replace("[partition]\n", "[partition]\nfeatures = \"/nonexistent.npy\"\n"),
    )
    .unwrap();
    let run = dir.path().join("run");
    let t0 = std::time::Instant::now();
    err(
        gsl().args(["run", "--config", p(&cfg), "--run-dir", p(&run), "--quiet"]).output().unwrap(),
        &["[partition] features", "nonexistent.npy"],
    );
    assert!(t0.elapsed().as_secs() < 20, "it trained first");
    assert!(!run.exists(), "a run directory was left behind");
}

/// A link planted inside `--out` is an error, never a way to write elsewhere.
#[test]
fn export_never_writes_through_a_link_inside_out() {
    let dir = tempfile::tempdir().unwrap();
    let (out, victim) = (dir.path().join("E"), dir.path().join("victim"));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::create_dir_all(&victim).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("faucet-0000")).unwrap();
    err(
        gsl().args(["env", "--suite-size", "2", "export", "--out", p(&out), "--force"]).output().unwrap(),
        &["faucet-0000", "a link"],
    );
    assert_eq!(std::fs::read_dir(&victim).unwrap().count(), 0, "wrote into the link's target");
}

/// While the local driver trains specialist 0, a `gsl specialist` task for it is turned away.
#[test]
fn a_specialist_task_beside_the_local_driver_is_turned_away() {
    let dir = tempfile::tempdir().unwrap();
    // Specialists long enough (seconds) that the task surely meets one training.
    let cfg = dir.path().join("long.toml");
    std::fs::write(&cfg, common::TINY.replace("[specialist]\nsteps = 6000", "[specialist]\nsteps = 400000"))
        .unwrap();
    let run = dir.path().join("run");
    let mut driver = start_run(&cfg, &run);
    let metrics = run.join("phases/specialist-0/metrics.csv");
    let t0 = std::time::Instant::now();
    while !metrics.exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(metrics.exists(), "the driver never reached specialist 0");
    let task = gsl().args(["specialist", "--run-dir", p(&run), "--index", "0"]).output().unwrap();
    assert!(!run.join("phases/specialist-0/DONE").exists(), "specialist 0 finished first: lengthen it");
    driver.kill().unwrap();
    driver.wait().unwrap();
    err(task, &["specialist-0", "is in use"]);
}
