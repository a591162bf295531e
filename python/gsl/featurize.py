"""`gsl.features`: one feature vector per object, as `gsl features` computes it."""

from __future__ import annotations

import os
from typing import Optional, Union

import numpy as np

from gsl import _gsl

ENCODERS = ("pointnet2", "shape-hist")


def features(
    objects: Optional[Union[str, os.PathLike]] = None,
    objects_meta: Optional[Union[str, os.PathLike]] = None,
    suite_size: int = 60,
    suite_seed: int = 0,
    encoder: str = "pointnet2",
    weights: Optional[Union[str, os.PathLike]] = None,
    points: int = 10_000,
    seed: int = 0,
    suite_version: Optional[int] = None,
) -> tuple[list[str], np.ndarray]:
    """(ids, features [n, d] float64) of the built-in suite (`suite_size`, `suite_seed`,
    `suite_version`: the Panda's, 2, unless given) or of
    the objects in a folder (`objects`: URDF object folders, .obj/.ply/.stl meshes, .npy/.xyz/.ply
    clouds; with `objects_meta`, exactly the objects ManiSkill2's metadata names). `encoder`:
    "pointnet2" (the built-in weights, or `weights`, a safetensors file) or "shape-hist";
    `points` sampled per surface. The same numbers `gsl features` writes to its .npy; feed them to
    `gsl.partition`. Bad input raises ValueError with gsl's message.
    """
    fs = lambda p: None if p is None else os.fspath(p)  # noqa: E731
    version = None if suite_version is None else int(suite_version)
    return _gsl.features(
        fs(objects), fs(objects_meta), int(suite_size), int(suite_seed), encoder, fs(weights), int(points), int(seed), version
    )
