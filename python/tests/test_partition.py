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
