//! `gsl partition` as a user runs it: files in, JSON out, one-line errors with exit code 2.

use gsl::feature_file::{ids_csv_bytes, npy_bytes};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gsl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gsl")).args(args).output().expect("run gsl")
}

fn write(dir: &Path, name: &str, body: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// Twelve variations in three obvious families (directions in 3-D), with ids.
fn families_csv() -> String {
    let mut s = String::from("id,f1,f2,f3\n");
    for i in 0..12 {
        let jitter = 0.05 * (i / 3) as f64;
        let row = match i % 3 {
            0 => [1.0, jitter, 0.0],
            1 => [0.0, 1.0, jitter],
            _ => [jitter, 0.0, 1.0],
        };
        s += &format!("faucet-{i:04},{},{},{}\n", row[0], row[1], row[2]);
    }
    s
}

fn ok_json(out: Output) -> Value {
    assert!(out.status.success(), "gsl failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn csv_with_ids_groups_families_and_reports_every_field() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "feats.csv", families_csv().as_bytes());
    // A random split of three separable families costs more than any grouping by feature.
    let random =
        ok_json(gsl(&["partition", "--features", f.to_str().unwrap(), "-k", "3", "--method", "random"]));
    let random_cost = random["cost"].as_f64().unwrap();
    for method in ["kmeans", "balanced-greedy", "balanced-optimal"] {
        let v =
            ok_json(gsl(&["partition", "--features", f.to_str().unwrap(), "-k", "3", "--method", method]));
        assert_eq!(v["method"], method);
        assert_eq!(v["n"], 12);
        assert_eq!(v["k"], 3);
        assert_eq!(v["sizes"], serde_json::json!([4, 4, 4]));
        assert_eq!(v["ids"][5], "faucet-0005");
        assert_eq!(v["explained_variance_ratio"].as_array().unwrap().len(), 2);
        assert_eq!(v["centroids"].as_array().unwrap().len(), 3);
        assert!(v["cost"].as_f64().unwrap() < random_cost, "{method}: {} vs random {random_cost}", v["cost"]);
        // Each group is one family: ids whose number has the same remainder mod 3.
        for g in v["groups"].as_array().unwrap() {
            let fams: Vec<u32> = g
                .as_array()
                .unwrap()
                .iter()
                .map(|id| id.as_str().unwrap()[7..].parse::<u32>().unwrap() % 3)
                .collect();
            assert!(fams.iter().all(|&f| f == fams[0]), "{method}: mixed group {g}");
        }
        let labels = v["labels"].as_array().unwrap();
        for (gi, g) in v["groups"].as_array().unwrap().iter().enumerate() {
            for id in g.as_array().unwrap() {
                let row: usize = id.as_str().unwrap()[7..].parse().unwrap();
                assert_eq!(labels[row], gi);
            }
        }
    }
}

#[test]
fn same_seed_gives_identical_bytes_and_out_file_matches_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "feats.csv", families_csv().as_bytes());
    let f = f.to_str().unwrap();
    let a = gsl(&["partition", "--features", f, "-k", "4", "--method", "random", "--seed", "7"]);
    let b = gsl(&["partition", "--features", f, "-k", "4", "--method", "random", "--seed", "7"]);
    assert!(a.status.success());
    assert_eq!(a.stdout, b.stdout);
    let c = gsl(&["partition", "--features", f, "-k", "4", "--method", "random", "--seed", "8"]);
    assert_ne!(a.stdout, c.stdout);
    let out = dir.path().join("p.json");
    let d = gsl(&[
        "partition",
        "--features",
        f,
        "-k",
        "4",
        "--method",
        "random",
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(d.status.success() && d.stdout.is_empty());
    assert_eq!(std::fs::read(&out).unwrap(), a.stdout);
}

#[test]
fn npy_f64_f32_and_csv_agree_and_sidecar_ids_are_used() {
    let dir = tempfile::tempdir().unwrap();
    let csv = write(dir.path(), "feats.csv", families_csv().as_bytes());
    let table = gsl::feature_file::load(&csv).unwrap();
    let (n, d) = (table.points.n(), table.points.d());
    let npy = write(dir.path(), "feats.npy", &npy_bytes(n, d, table.points.as_slice()).unwrap());
    write(dir.path(), "feats.ids.csv", &ids_csv_bytes(&table.ids));
    let from_csv = ok_json(gsl(&["partition", "--features", csv.to_str().unwrap(), "-k", "3"]));
    let from_npy = ok_json(gsl(&["partition", "--features", npy.to_str().unwrap(), "-k", "3"]));
    assert_eq!(from_csv, from_npy);

    // f32 without a sidecar: ids are row numbers, grouping the same.
    let f32_path = dir.path().join("single.npy");
    {
        use npyz::WriterBuilder;
        let mut w = npyz::WriteOptions::<f32>::new()
            .default_dtype()
            .writer(std::fs::File::create(&f32_path).unwrap())
            .shape(&[n as u64, d as u64])
            .begin_nd()
            .unwrap();
        w.extend(table.points.as_slice().iter().map(|&v| v as f32)).unwrap();
        w.finish().unwrap();
    }
    let from_f32 = ok_json(gsl(&["partition", "--features", f32_path.to_str().unwrap(), "-k", "3"]));
    assert_eq!(from_f32["ids"][3], "3");
    assert_eq!(from_f32["labels"], from_csv["labels"]);
}

#[test]
fn no_pca_and_no_normalize_switch_preprocessing_off() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "feats.csv", b"3,0\n4,0\n0,5\n0,6\n");
    let v = ok_json(gsl(&[
        "partition",
        "--features",
        f.to_str().unwrap(),
        "-k",
        "2",
        "--no-pca",
        "--no-normalize",
    ]));
    assert_eq!(v["explained_variance_ratio"], Value::Null);
    assert_eq!(v["pca_dims"], Value::Null);
    assert_eq!(v["ids"], serde_json::json!(["0", "1", "2", "3"]));
    // Raw coordinates: the centroids are the group means (3.5, 0) and (0, 5.5).
    let mut cents: Vec<Vec<f64>> = serde_json::from_value(v["centroids"].clone()).unwrap();
    cents.sort_by(|a, b| b[0].total_cmp(&a[0]));
    assert_eq!(cents, vec![vec![3.5, 0.0], vec![0.0, 5.5]]);
    assert_eq!(v["cost"], 0.25 * 4.0);
}

/// Runs gsl on a bad input; it must exit 2 with one line naming the problem and write nothing.
fn assert_rejected(dir: &Path, file: &Path, extra: &[&str], needles: &[&str]) {
    let out_path = dir.join("must-not-exist.json");
    let mut args =
        vec!["partition", "--features", file.to_str().unwrap(), "--out", out_path.to_str().unwrap()];
    if !extra.contains(&"-k") {
        args.extend(["-k", "2"]);
    }
    args.extend(extra);
    let out = gsl(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "args {args:?} stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr {err:?} should mention {n:?}");
    }
    assert!(!err.contains("panicked"));
    assert!(!out_path.exists(), "partial output left behind");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn bad_input_gets_a_one_line_error_exit_2_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write(d, "good.csv", families_csv().as_bytes());
    let cases: Vec<(PathBuf, Vec<&str>, Vec<&str>)> = vec![
        (write(d, "empty.csv", b""), vec![], vec!["empty.csv", "no feature rows"]),
        (write(d, "header-only.csv", b"id,a,b\n"), vec![], vec!["no feature rows"]),
        (
            write(d, "ragged.csv", b"1,2,3\n4,5\n"),
            vec![],
            vec!["ragged.csv", "line 2", "2 fields", "expected 3"],
        ),
        (
            write(d, "text.csv", b"id,a,b\nx,1,2\ny,3,oops\n"),
            vec![],
            vec!["line 3", "column 3 ('b')", "'oops'"],
        ),
        (
            write(d, "nan.csv", b"1,2\nNaN,3\n"),
            vec![],
            vec!["nan.csv", "line 2", "column 1", "NaN", "not finite"],
        ),
        (write(d, "inf.csv", b"1,2\n3,inf\n"), vec![], vec!["line 2", "column 2", "inf"]),
        (
            write(d, "dup.csv", b"id,a\nf1,1\nf2,2\nf1,3\n"),
            vec![],
            vec!["duplicate id 'f1'", "lines 2 and 4"],
        ),
        (good.clone(), vec!["-k", "0"], vec!["k must be at least 1"]),
        (good.clone(), vec!["-k", "13"], vec!["k = 13", "12"]),
        (good.clone(), vec!["--pca", "4"], vec!["PCA to 4", "feature dimension (3)"]),
        (d.join("missing.csv"), vec![], vec!["missing.csv", "cannot read"]),
        (write(d, "feats.txt", b"1,2\n"), vec![], vec!["feats.txt", "unsupported extension"]),
        (write(d, "zero.csv", b"1,2\n0,0\n3,4\n"), vec![], vec!["variation '1' (row 1)", "zero L2 norm"]),
        (write(d, "garbage.npy", b"not numpy at all"), vec![], vec!["garbage.npy", "not a valid .npy"]),
        (
            write(d, "nan.npy", &npy_bytes(3, 2, &[1.0, 2.0, 3.0, f64::NAN, 5.0, 6.0]).unwrap()),
            vec![],
            vec!["nan.npy", "element [1, 1]", "NaN"],
        ),
    ];
    for (file, extra, needles) in cases {
        assert_rejected(d, &file, &extra, &needles);
    }
    // A sidecar with the wrong number of ids.
    let npy = write(d, "short.npy", &npy_bytes(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap());
    write(d, "short.ids.csv", b"id\na\nb\n");
    assert_rejected(d, &npy, &[], &["short.ids.csv", "2 ids", "3 rows"]);
    // An existing output file is left untouched by a failing run.
    let out = d.join("keep.json");
    std::fs::write(&out, b"old").unwrap();
    let r =
        gsl(&["partition", "--features", good.to_str().unwrap(), "-k", "99", "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read(&out).unwrap(), b"old");
}

#[test]
fn unknown_method_and_conflicting_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "feats.csv", families_csv().as_bytes());
    let f = f.to_str().unwrap();
    let out = gsl(&["partition", "--features", f, "-k", "2", "--method", "spectral"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown partition method 'spectral'"));
    let out = gsl(&["partition", "--features", f, "-k", "2", "--pca", "3", "--no-pca"]);
    assert_eq!(out.status.code(), Some(2));
}
