//! `gsl features` feeding `gsl partition`, and its errors.

use gsl_partition::metrics::adjusted_rand_index;
use serde_json::Value;
use std::collections::HashMap;
use std::process::{Command, Output};

fn gsl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gsl")).args(args).output().expect("run gsl")
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "gsl failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

#[test]
fn suite_features_partition_by_family_better_than_chance() {
    let dir = tempfile::tempdir().unwrap();
    let feats = dir.path().join("feats.npy");
    ok(gsl(&["features", "--suite", "faucet", "--encoder", "shape-hist", "--out", feats.to_str().unwrap()]));
    assert!(dir.path().join("feats.ids.csv").exists());
    let ari = family_ari(&feats, &[]); // balanced-greedy, PCA 2: the defaults
                                       // Measured 0.245 with the shape-distribution descriptor; random features give about 0.
    assert!(ari > 0.15, "ARI against the true families {ari}");
    // Same seed, same bytes.
    let again = dir.path().join("again.npy");
    ok(gsl(&["features", "--suite", "faucet", "--encoder", "shape-hist", "--out", again.to_str().unwrap()]));
    assert_eq!(std::fs::read(&feats).unwrap(), std::fs::read(&again).unwrap());
}

/// The adjusted Rand index of `gsl partition` on these features against the true families.
fn family_ari(feats: &std::path::Path, extra: &[&str]) -> f64 {
    let mut args = vec!["partition", "--features", feats.to_str().unwrap(), "-k", "5"];
    args.extend(extra);
    let p: Value = serde_json::from_slice(&ok(gsl(&args)).stdout).unwrap();
    let list: Value = serde_json::from_slice(&ok(gsl(&["env", "list", "--json"])).stdout).unwrap();
    let fam: HashMap<String, String> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["id"].as_str().unwrap().to_string(), r["family"].as_str().unwrap().to_string()))
        .collect();
    let names: Vec<String> =
        fam.values().cloned().collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let truth: Vec<usize> = p["ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|id| names.iter().position(|n| n == &fam[id.as_str().unwrap()]).unwrap())
        .collect();
    let labels: Vec<usize> = serde_json::from_value(p["labels"].clone()).unwrap();
    adjusted_rand_index(&labels, &truth)
}

#[test]
fn the_pretrained_pointnet_finds_the_families_better_than_the_descriptor() {
    let dir = tempfile::tempdir().unwrap();
    let (pn, sh) = (dir.path().join("pn.npy"), dir.path().join("sh.npy"));
    ok(gsl(&["features", "--suite", "faucet", "--out", pn.to_str().unwrap()])); // pointnet2 is the default
    ok(gsl(&["features", "--suite", "faucet", "--encoder", "shape-hist", "--out", sh.to_str().unwrap()]));
    let (a, b) = (
        family_ari(&pn, &["--method", "kmeans", "--no-pca"]),
        family_ari(&sh, &["--method", "kmeans", "--no-pca"]),
    );
    // Measured: 0.698 vs 0.286.
    assert!(a > 0.5 && a > b + 0.2, "PointNet++ ARI {a}, shape-hist {b}");
}

#[test]
fn objects_folders_mix_urdf_meshes_and_clouds() {
    let dir = tempfile::tempdir().unwrap();
    let objs = dir.path().join("objs");
    ok(gsl(&["env", "--suite-size", "2", "export", "--out", objs.to_str().unwrap()]));
    std::fs::write(
        objs.join("tetra.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    std::fs::write(
        objs.join("cloud.xyz"),
        // Enough points for PointNet++'s first layer (256 centres).
        (0..400)
            .map(|i| format!("{} {} {}\n", i as f32 * 0.01, (i % 7) as f32 * 0.1, (i % 3) as f32 * 0.2))
            .collect::<String>(),
    )
    .unwrap();
    let out = dir.path().join("f.npy");
    ok(gsl(&["features", "--objects", objs.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    let ids = std::fs::read_to_string(dir.path().join("f.ids.csv")).unwrap();
    assert_eq!(ids, "id\ncloud\nfaucet-0000\nfaucet-0001\ntetra\n");
    ok(gsl(&["partition", "--features", out.to_str().unwrap(), "-k", "2"]));
}

#[test]
fn bad_requests_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.npy");
    let o = out.to_str().unwrap();
    let check = |args: &[&str], needle: &str| {
        let r = gsl(args);
        assert_eq!(r.status.code(), Some(2));
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains(needle), "{e:?} should mention {needle:?}");
    };
    check(&["features", "--out", o], "give --suite faucet or --objects DIR");
    check(&["features", "--objects", dir.path().to_str().unwrap(), "--out", o], "no objects");
    std::fs::write(dir.path().join("flat.obj"), "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    check(&["features", "--objects", dir.path().to_str().unwrap(), "--out", o], "area is zero");
    assert!(!out.exists());
}

#[test]
fn pointnet2_features_from_given_weights() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pn.npy");
    let w = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../gsl-pointcloud/tests/fixtures/pointnet2_weights.safetensors"
    );
    ok(gsl(&[
        "features",
        "--suite",
        "faucet",
        "--suite-size",
        "6",
        "--encoder",
        "pointnet2",
        "--weights",
        w,
        "--points",
        "2000",
        "--out",
        out.to_str().unwrap(),
    ]));
    let bytes = std::fs::read(&out).unwrap();
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(npy.shape(), &[6, 1024]);
}
