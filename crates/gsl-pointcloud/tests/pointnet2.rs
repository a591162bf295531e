//! Parity with a PyTorch forward of the same architecture (scripts/make_pointnet2_fixture.py).

use gsl_pointcloud::load_points;
use gsl_pointcloud::pointnet2::PointNet2;
use std::path::Path;

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn reproduces_the_pytorch_forward_within_1e_4() {
    let net = PointNet2::load(&fixture("pointnet2_weights.safetensors")).unwrap();
    assert_eq!(net.feature_dim(), 1024);
    let input = load_points(&fixture("pointnet2_input.npy")).unwrap();
    let bytes = std::fs::read(fixture("pointnet2_expected.npy")).unwrap();
    let expected: Vec<f32> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
    let got = net.encode(&input).unwrap();
    assert_eq!(got.len(), expected.len());
    let worst = got.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    eprintln!("max |ours − pytorch| = {worst:e}");
    assert!(worst < 1e-4, "max |ours − pytorch| = {worst}");
}

#[test]
fn bad_weights_and_small_clouds_are_named_errors() {
    let net = PointNet2::load(&fixture("pointnet2_weights.safetensors")).unwrap();
    let few = vec![[0.0f32; 3]; 100];
    assert!(net.encode(&few).unwrap_err().to_string().contains("100 points, but at least 512"));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.safetensors");
    std::fs::write(&p, b"not safetensors").unwrap();
    assert!(PointNet2::load(&p).is_err());
    // A file without the sa1 tensors.
    let data = [0u8; 16];
    let t = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![4], &data).unwrap();
    std::fs::write(&p, safetensors::serialize([("fc1.bias", t)], &None).unwrap()).unwrap();
    assert!(PointNet2::load(&p).unwrap_err().to_string().contains("missing tensor 'sa1.mlp_convs.0.weight'"));
}
