//! `gsl env` as a user runs it.

use serde_json::Value;
use std::process::{Command, Output};

fn gsl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gsl")).args(args).output().expect("run gsl")
}

fn json(out: Output) -> Value {
    assert!(out.status.success(), "gsl failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn list_and_info_describe_the_suite() {
    let list = json(gsl(&["env", "list", "--json"]));
    let rows = list.as_array().unwrap();
    assert_eq!(rows.len(), 60);
    assert_eq!(rows[7]["id"], "faucet-0007");
    for r in rows {
        assert!(r["family"].is_string() && r["num_handles"].as_u64().unwrap() >= 1);
    }
    let info = json(gsl(&["env", "info", "faucet-0007", "--json"]));
    assert_eq!(info["id"], "faucet-0007");
    assert_eq!(info["family"], rows[7]["family"]);
    assert!(info["params"]["scale"].as_f64().unwrap() > 0.0);
    assert_eq!(
        info["joints"].as_array().unwrap().iter().filter(|j| j["switch"] == true).count() as u64,
        info["num_handles"].as_u64().unwrap()
    );
}

#[test]
fn export_writes_the_partnet_layout_and_objects_reads_it_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("suite");
    let o = gsl(&["env", "--suite-size", "6", "export", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for i in 0..6 {
        let f = out.join(format!("faucet-{i:04}"));
        for file in ["mobility.urdf", "semantics.txt", "info.json", "textured_objs/base.obj"] {
            assert!(f.join(file).exists(), "{} missing", f.join(file).display());
        }
    }
    let built_in = json(gsl(&["env", "--suite-size", "6", "list", "--json"]));
    let from_disk = json(gsl(&["env", "--objects", out.to_str().unwrap(), "list", "--json"]));
    assert_eq!(built_in, from_disk);
}

#[test]
fn rollout_reports_expert_and_random() {
    let expert =
        json(gsl(&["env", "rollout", "faucet-0003", "--policy", "expert", "--episodes", "10", "--json"]));
    assert_eq!(expert["id"], "faucet-0003");
    assert_eq!(expert["episodes"], 10);
    assert!(expert["success_rate"].as_f64().unwrap() >= 0.9, "{expert}");
    let random =
        json(gsl(&["env", "rollout", "faucet-0003", "--policy", "random", "--episodes", "3", "--json"]));
    assert!(random["success_rate"].as_f64().unwrap() < expert["success_rate"].as_f64().unwrap());
    assert_eq!(random["mean_length"], 200.0);
    // Same seed, same numbers.
    let again =
        json(gsl(&["env", "rollout", "faucet-0003", "--policy", "random", "--episodes", "3", "--json"]));
    assert_eq!(random, again);
}

#[test]
fn unknown_ids_and_bad_object_folders_are_errors() {
    let o = gsl(&["env", "info", "faucet-0123"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown variation 'faucet-0123'"));
    let dir = tempfile::tempdir().unwrap();
    let o = gsl(&["env", "--objects", dir.path().to_str().unwrap(), "list"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no object folders"));
}

#[test]
fn spec_describes_each_agents_spaces_and_rejects_invalid_combinations() {
    let panda = json(gsl(&["env", "spec", "--json"]));
    assert_eq!(
        (panda["agent"].as_str(), panda["obs_dim"].as_u64(), panda["action_dim"].as_u64()),
        (Some("panda"), Some(40), Some(7))
    );
    assert_eq!(panda["obs_names"].as_array().unwrap().len(), 40);
    assert_eq!(panda["obs_names"][39], "angle_dist");
    assert_eq!((panda["control_hz"].as_f64(), panda["physics_hz"].as_f64()), (Some(20.0), Some(500.0)));
    let joints =
        json(gsl(&["env", "spec", "--controller", "pd_joint_delta_pos", "--obs", "privileged", "--json"]));
    assert_eq!((joints["obs_dim"].as_u64(), joints["action_dim"].as_u64()), (Some(49), Some(8)));
    let tip = json(gsl(&["env", "spec", "--agent", "fingertip", "--json"]));
    assert_eq!((tip["obs_dim"].as_u64(), tip["action_dim"].as_u64()), (Some(22), Some(3)));
    assert_eq!(tip["controller"], "pd_ee_delta_pos");
    let bad = gsl(&["env", "spec", "--agent", "fingertip", "--controller", "pd_ee_delta_pose"]);
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("valid: pd_ee_delta_pos"), "{msg}");
    let bad = gsl(&["env", "spec", "--agent", "ur5"]);
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && msg.contains("panda") && msg.contains("fingertip"), "{msg}");
}

#[test]
fn any_task_key_can_be_set_from_the_command_line() {
    let spec = json(gsl(&["env", "spec", "--task", "substeps=10", "--task", "control_hz=10.0", "--json"]));
    assert_eq!((spec["control_hz"].as_f64(), spec["physics_hz"].as_f64()), (Some(10.0), Some(100.0)));
    for (arg, needle) in [
        ("substeps", "expected KEY=VALUE"),
        ("substeps=0", "substeps = 0 must be between 1 and 1000"),
        ("substeps=ten", "--task substeps=ten: invalid type"),
        ("bogus=1", "--task bogus=1: unknown field `bogus`"),
    ] {
        let o = gsl(&["env", "spec", "--task", arg]);
        let msg = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && msg.contains(needle), "--task {arg}: {msg}");
    }
}

#[test]
fn real_style_object_folders_are_described_rolled_out_and_encoded() {
    let fixture =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../gsl-env/tests/fixtures/partnet-style");
    let f = fixture.to_str().unwrap();
    let info = gsl(&["env", "--objects", f, "info", "8002"]);
    assert!(info.status.success(), "{}", String::from_utf8_lossy(&info.stderr));
    let text = String::from_utf8_lossy(&info.stdout);
    for needle in [
        "mobility_cvx.urdf",
        "0.3 m rule",
        "switches from semantics.txt: joint_0",
        "left out",
        "link_2",
        "prismatic",
    ] {
        assert!(text.contains(needle), "{text} should mention {needle:?}");
    }
    let rollout = json(gsl(&[
        "env",
        "--objects",
        f,
        "--agent",
        "fingertip",
        "rollout",
        "8001",
        "--episodes",
        "4",
        "--json",
    ]));
    assert!(rollout["success_rate"].as_f64().unwrap() >= 0.75, "{rollout}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.npy");
    let o = gsl(&["features", "--objects", f, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(dir.path().join("f.ids.csv")).unwrap().lines().count(), 3);
    // Metadata picks the objects and their switches.
    let meta = dir.path().join("info_faucet_train.json");
    std::fs::write(&meta, r#"{"8001": {"semantics": [["link_1", "hinge", "switch"]]}}"#).unwrap();
    let list =
        json(gsl(&["env", "--objects", f, "--objects-meta", meta.to_str().unwrap(), "list", "--json"]));
    assert_eq!(list.as_array().unwrap().len(), 1);
    assert_eq!(list[0]["switches"], serde_json::json!(["joint_1"]));
}
