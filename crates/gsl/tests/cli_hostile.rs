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

/// An NPY header as numpy writes it, with `data` after it.
fn npy(header: &str, data: &[u8]) -> Vec<u8> {
    let mut h = header.to_string();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    b.extend_from_slice(h.as_bytes());
    b.extend_from_slice(data);
    b
}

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
