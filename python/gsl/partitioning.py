"""`gsl.partition`: the same partitioning as `gsl partition`, on a numpy array."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from gsl import _gsl

METHODS = ("random", "kmeans", "balanced-greedy", "balanced-optimal")


def partition(
    features,
    k: int,
    method: str = "balanced-greedy",
    pca: Optional[int] = 2,
    normalize: bool = True,
    seed: int = 0,
    n_init: int = 10,
    ids: Optional[Sequence[str]] = None,
) -> dict:
    """Splits the rows of `features` ([n, d]) into `k` groups, as `gsl partition` does: rows L2
    normalised (`normalize`), reduced by PCA to `pca` dimensions (None: keep d), then `method`
    ("balanced-greedy" is the paper's rule; "balanced-optimal" exact balanced k-means; "kmeans";
    "random").

    Returns a dict: `labels` (int array [n], group of each row), `groups` (row indices per group,
    or the `ids` when given), `sizes`, `centroids` ([k, dims] in the reduced space), `cost` (sum
    of squared distances to the group centroid there) and `explained_variance_ratio`. Bad input
    raises ValueError with gsl's message.
    """
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"features must be a 2-d array [n, d], got shape {x.shape}")
    if ids is not None and len(ids) != x.shape[0]:
        raise ValueError(f"{len(ids)} ids for {x.shape[0]} rows")
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"k = {k!r} must be a positive integer")
    out = _gsl.partition(np.ascontiguousarray(x), int(k), method, None if pca is None else int(pca), bool(normalize), int(seed), int(n_init))
    out["labels"] = out["labels"].astype(np.int64)
    if ids is not None:
        out["groups"] = [[ids[i] for i in g] for g in out["groups"]]
    return out
