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

/// The pipeline's partition (balanced greedy, PCA to 2) of a suite's features recovers its
/// families better than chance: the shape histogram on suite version 1, PointNet++ (the default
/// encoder) on version 2. Not the histogram on version 2: with every faucet scaled to 0.30 m it
/// loses the size that told families apart there (ARI 0.09 against a chance ceiling of 0.10,
/// measured 2026-12-21; version 1: 0.19; PointNet++ on version 2: 0.29). Both versions number
/// their families the same way, so `env list` gives the truth for either.
#[test]
fn suite_features_partition_by_family_better_than_chance() {
    let dir = tempfile::tempdir().unwrap();
    for (version, encoder) in [("1", "shape-hist"), ("2", "pointnet2")] {
        let feats = dir.path().join(format!("feats-{version}.npy"));
        let args =
            ["features", "--suite", "faucet", "--suite-version", version, "--encoder", encoder, "--out"];
        ok(gsl(&[&args[..], &[feats.to_str().unwrap()]].concat()));
        assert!(dir.path().join(format!("feats-{version}.ids.csv")).exists());
        let (labels, truth) = family_labels(&feats, &[]); // balanced-greedy, PCA 2: the defaults
        let ari = adjusted_rand_index(&labels, &truth);
        // The reference is chance, not a number we measured: the same group sizes dealt at random.
        let chance = chance_ari_ceiling(&labels, &truth);
        assert!(
            ari > chance,
            "version {version}, {encoder}: ARI against the families {ari}, chance reaches {chance}"
        );
        // Same seed, same bytes.
        let again = dir.path().join(format!("again-{version}.npy"));
        ok(gsl(&[&args[..], &[again.to_str().unwrap()]].concat()));
        assert_eq!(std::fs::read(&feats).unwrap(), std::fs::read(&again).unwrap());
    }
}

/// `gsl partition`'s groups on these features and the true families, in the same order.
fn family_labels(feats: &std::path::Path, extra: &[&str]) -> (Vec<usize>, Vec<usize>) {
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
    (labels, truth)
}

/// The largest adjusted Rand index of 1,000 random shuffles of `labels` (same group sizes)
/// against `truth`: what a partition that ignores the features reaches by luck, p < 0.001.
fn chance_ari_ceiling(labels: &[usize], truth: &[usize]) -> f64 {
    let mut shuffled = labels.to_vec();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut best = f64::NEG_INFINITY;
    for _ in 0..1000 {
        for i in (1..shuffled.len()).rev() {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            shuffled.swap(i, ((state >> 33) % (i as u64 + 1)) as usize);
        }
        best = best.max(adjusted_rand_index(&shuffled, truth));
    }
    best
}

#[test]
fn the_pretrained_pointnet_finds_the_families_better_than_the_descriptor() {
    let dir = tempfile::tempdir().unwrap();
    let (pn, sh) = (dir.path().join("pn.npy"), dir.path().join("sh.npy"));
    ok(gsl(&["features", "--suite", "faucet", "--out", pn.to_str().unwrap()])); // pointnet2 is the default
    ok(gsl(&["features", "--suite", "faucet", "--encoder", "shape-hist", "--out", sh.to_str().unwrap()]));
    let (pn_labels, truth) = family_labels(&pn, &["--method", "kmeans", "--no-pca"]);
    let (sh_labels, sh_truth) = family_labels(&sh, &["--method", "kmeans", "--no-pca"]);
    let (a, b) = (adjusted_rand_index(&pn_labels, &truth), adjusted_rand_index(&sh_labels, &sh_truth));
    // The claim is the comparison (`docs/features-and-partition.md`: 0.698 vs 0.286), each above chance.
    let chance = chance_ari_ceiling(&pn_labels, &truth).max(chance_ari_ceiling(&sh_labels, &sh_truth));
    assert!(a > b && b > chance, "PointNet++ ARI {a}, shape-hist {b}, chance reaches {chance}");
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
