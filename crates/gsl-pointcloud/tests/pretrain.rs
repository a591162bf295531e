//! The hand-written PointNet++ backward against finite differences, and a short training run
//! that must learn something.

use gsl_pointcloud::corpus;
use gsl_pointcloud::pretrain::{accuracy, train, Net, PretrainConfig};

fn tiny() -> PretrainConfig {
    PretrainConfig {
        sa: vec![(16, 0.5, 8, vec![4, 4]), (4, 0.8, 4, vec![4, 6]), (0, 0.0, 0, vec![6, 8])],
        head: vec![5],
        input_points: 32,
        batch: 4,
        steps: 10,
        ..PretrainConfig::default()
    }
}

#[test]
fn backward_matches_finite_differences() {
    let mut net = Net::new(tiny());
    let (label, pts) = corpus::sample(3, 32, 1);
    let mut g = vec![0.0f32; net.params.len()];
    net.loss_and_grad(&pts, label, &mut g);
    let (mut agree, mut checked) = (0, 0);
    for i in (0..net.params.len()).step_by(3) {
        let orig = net.params[i];
        let h = 1e-3f32;
        net.params[i] = orig + h;
        let up = net.loss_and_grad(&pts, label, &mut vec![0.0; g.len()]).0;
        net.params[i] = orig - h;
        let down = net.loss_and_grad(&pts, label, &mut vec![0.0; g.len()]).0;
        net.params[i] = orig;
        let numeric = (up - down) / (2.0 * h);
        checked += 1;
        if (numeric - g[i]).abs() <= 2e-3 + 2e-2 * numeric.abs() {
            agree += 1;
        }
    }
    // ReLU kinks and max-pool switches make a few finite differences meaningless.
    assert!(agree as f64 >= 0.95 * checked as f64, "{agree}/{checked} parameters agree");
}

#[test]
fn a_short_run_learns_above_chance() {
    let cfg = PretrainConfig {
        steps: 60,
        batch: 12,
        input_points: 256,
        sa: vec![(64, 0.3, 16, vec![16, 32]), (16, 0.6, 16, vec![32, 64]), (0, 0.0, 0, vec![64, 128])],
        head: vec![64],
        ..PretrainConfig::default()
    };
    let net = train(cfg, |_, _, _| {});
    let acc = accuracy(&net, 999, 0, 120);
    // 12 classes: chance is 8.3%.
    assert!(acc > 0.25, "held-out accuracy {acc}");
}

#[test]
fn saved_weights_load_for_inference_and_give_the_same_features_bit_for_bit() {
    use gsl_pointcloud::pointnet2::PointNet2;
    use gsl_pointcloud::pretrain::save;
    let net = train(PretrainConfig { steps: 3, ..tiny() }, |_, _, _| {});
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.safetensors");
    save(&net, &p, 0.5).unwrap();
    let inference = PointNet2::load(&p).unwrap();
    let (back, acc) = Net::load(&p).unwrap();
    assert_eq!(acc, 0.5);
    assert_eq!(back.params, net.params);
    let (_, pts) = corpus::sample(7, 32, 3);
    let a = net.encode(&pts);
    let b = inference.encode(&pts).unwrap();
    // One set-abstraction forward and one layer forward serve both (the saved batch norm is the
    // identity, so the folded scale is exactly 1): the features agree bit for bit.
    assert_eq!(a, b);
}

/// The weights that ship in `weights/`: reload them and recompute the held-out accuracy their
/// metadata records (deterministic: same corpus seed, same network).
#[test]
fn shipped_weights_reach_their_recorded_accuracy() {
    use gsl_pointcloud::pretrain::holdout_seed;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../weights/pointnet2_ssg_corpus.safetensors");
    let (net, recorded) = Net::load(std::path::Path::new(path)).unwrap();
    let holdout = 240;
    let acc = accuracy(&net, holdout_seed(0), 0, holdout);
    assert!((acc - recorded).abs() < 1e-3, "recomputed {acc}, recorded {recorded}");
    assert!(acc > 0.8, "held-out accuracy {acc}");
}

#[test]
fn loading_bad_weights_is_an_error_naming_the_file() {
    use gsl_pointcloud::GeometryError;
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.safetensors");
    assert!(
        matches!(Net::load(&missing), Err(GeometryError::WeightsRead { ref path, .. }) if *path == missing)
    );
    // A file with the right metadata whose first tensor has the wrong size, then none at all.
    let write = |name: &str, tensors: Vec<(&str, Vec<f32>, Vec<usize>)>| {
        let data: Vec<(String, Vec<u8>, Vec<usize>)> = tensors
            .into_iter()
            .map(|(n, v, shape)| (n.to_string(), v.iter().flat_map(|x| x.to_le_bytes()).collect(), shape))
            .collect();
        let views: Vec<(String, safetensors::tensor::TensorView)> = data
            .iter()
            .map(|(n, b, shape)| {
                (
                    n.clone(),
                    safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b).unwrap(),
                )
            })
            .collect();
        let meta = std::collections::HashMap::from([
            ("training_config".to_string(), serde_json::to_string(&tiny()).unwrap()),
            ("heldout_accuracy".to_string(), "0.5".to_string()),
        ]);
        let path = dir.path().join(name);
        std::fs::write(&path, safetensors::serialize(views, &Some(meta)).unwrap()).unwrap();
        path
    };
    let wrong = write("wrong.safetensors", vec![("sa1.mlp_convs.0.weight", vec![0.0; 5], vec![5, 1])]);
    let err = Net::load(&wrong).unwrap_err();
    assert!(
        matches!(err, GeometryError::TensorShape { ref name, .. } if name == "sa1.mlp_convs.0.weight"),
        "{err}"
    );
    assert!(err.to_string().contains("wrong.safetensors"), "{err}");
    let empty = write("empty.safetensors", vec![]);
    assert!(matches!(Net::load(&empty), Err(GeometryError::MissingTensor { .. })));
}
