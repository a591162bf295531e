"""Writes crates/gsl-partition/tests/fixtures/pca.json: a PCA reference computed independently of
our Rust code, with numpy's LAPACK SVD (numpy.linalg.svd) of the centred data.

Run once: python3 scripts/make_pca_fixture.py  (needs numpy)."""
import json
import numpy as np

rng = np.random.default_rng(20261214)
# Anisotropic data so the components are well separated (no near-equal singular values).
x = rng.normal(size=(15, 6)) @ np.diag([5.0, 3.0, 2.0, 1.0, 0.5, 0.2]) @ np.linalg.qr(rng.normal(size=(6, 6)))[0]
xc = x - x.mean(axis=0)
u, s, vt = np.linalg.svd(xc, full_matrices=False)
dims = 3
proj = xc @ vt[:dims].T
json.dump(
    {
        "x": x.tolist(),
        "dims": dims,
        "components": vt[:dims].tolist(),
        "projection": proj.tolist(),
        "explained_variance_ratio": (s[:dims] ** 2 / (s**2).sum()).tolist(),
        "note": "components and projection columns are defined up to sign",
    },
    open("crates/gsl-partition/tests/fixtures/pca.json", "w"),
    indent=1,
)
