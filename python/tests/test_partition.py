import numpy as np
import pytest

import gsl


def features(n=24, d=6, seed=3):
    return np.random.default_rng(seed).normal(size=(n, d))


@pytest.mark.parametrize("method", ["balanced-greedy", "balanced-optimal", "kmeans", "random"])
def test_equals_the_cli(gsl_cli, tmp_path, method):
    x = features()
    path = tmp_path / "f.npy"
    np.save(path, x)
    cli = gsl_cli("partition", "--features", str(path), "-k", "4", "--method", method, "--seed", "2")
    out = gsl.partition(x, 4, method=method, seed=2)
    assert out["labels"].tolist() == cli["labels"]
    assert out["sizes"] == cli["sizes"]
    assert out["cost"] == pytest.approx(cli["cost"], rel=1e-12)
    assert np.allclose(out["centroids"], np.array(cli["centroids"]), rtol=0, atol=1e-12)
    assert out["explained_variance_ratio"] == pytest.approx(cli["explained_variance_ratio"])


def test_balanced_groups_and_ids():
    ids = [f"v{i}" for i in range(24)]
    out = gsl.partition(features(), 4, ids=ids, pca=None, normalize=False)
    assert out["sizes"] == [6, 6, 6, 6]
    assert sorted(sum(out["groups"], [])) == sorted(ids)
    assert out["explained_variance_ratio"] is None


def test_bad_input_raises_value_error_with_the_rust_message():
    with pytest.raises(ValueError, match="k = 30"):
        gsl.partition(features(), 30)
    x = features()
    x[3, 2] = np.nan
    with pytest.raises(ValueError, match="finite|NaN"):
        gsl.partition(x, 4)
    with pytest.raises(ValueError, match="unknown partition method .spectral. \(expected random"):
        gsl.partition(features(), 4, method="spectral")
    with pytest.raises(ValueError, match="2-d"):
        gsl.partition(np.zeros(5), 2)
    with pytest.raises(ValueError, match="zero L2 norm"):
        gsl.partition(np.zeros((6, 3)), 2)


@pytest.mark.parametrize("encoder", ["shape-hist", "pointnet2"])
def test_features_equal_the_cli(gsl_cli, tmp_path, encoder):
    import subprocess

    from conftest import gsl_binary

    out = tmp_path / "f.npy"
    subprocess.run(
        [gsl_binary(), "features", "--suite", "faucet", "--suite-size", "6", "--encoder", encoder,
         "--points", "2000", "--seed", "4", "--out", str(out)],
        check=True, capture_output=True,
    )
    ids, x = gsl.features(suite_size=6, encoder=encoder, points=2000, seed=4)
    assert ids == (tmp_path / "f.ids.csv").read_text().split()[1:]  # after the "id" header
    assert x.dtype == np.float64 and x.shape[0] == 6
    assert np.array_equal(x, np.load(out))
    # The pipeline's use: features straight into the partition.
    assert sorted(sum(gsl.partition(x, 2, ids=ids)["groups"], [])) == sorted(ids)


def test_features_bad_input():
    with pytest.raises(ValueError, match="unknown encoder 'pointnet3'"):
        gsl.features(suite_size=4, encoder="pointnet3")
    with pytest.raises(ValueError, match="between 16 and 1,000,000"):
        gsl.features(suite_size=4, points=3)
    with pytest.raises(ValueError, match="cannot read|no objects"):
        gsl.features(objects="/nonexistent/dir")
