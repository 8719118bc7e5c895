"""A small synthetic ALS scene (train and test_area1) with r1.5 features, shared by the tests of
the per-cloud modes and the height above ground."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pcss.classic.data import CHAPTER2_FEATURES
from pcss.datasets.convert import apply_class_map
from pcss.datasets.registry import load_dataset
from pcss.io import read


def make_als_scene(out, seed: int = 3):
    """(folder, class names, train, test_area1), each area (cloud, r1.5 features, tile, xyz)."""
    from pcss.datasets import synthetic
    from pcss.features import compute_features

    synthetic.generate_als(synthetic.AlsConfig(length=120.0, width=60.0, density=8.0), seed, out)
    cmap = load_dataset("synthetic_als").class_map()

    def area(name):
        cloud = read(out / f"{name}.las")
        xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])
        cls = apply_class_map(cloud.column("label").to_numpy(), cmap)
        features = pa.table(compute_features(xyz, "r1.5", list(CHAPTER2_FEATURES), threads=2))
        tile = pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "class": cls.astype(np.int32)})
        return cloud, features, tile, xyz

    return out, list(cmap.names), area("train"), area("test_area1")


@pytest.fixture(scope="session")
def als_scene(tmp_path_factory):
    return make_als_scene(tmp_path_factory.mktemp("scene"))
