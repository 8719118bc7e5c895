"""A small canonical cloud on disk for the command-line tests."""

from __future__ import annotations

import numpy as np
import pytest

from pcss import io


@pytest.fixture()
def cloud(tmp_path):
    rng = np.random.default_rng(1)
    n = 500
    table = io.make_table({"x": rng.random(n) * 10, "y": rng.random(n) * 10, "z": rng.random(n),
                           "class": rng.integers(0, 2, n).astype(np.int32)})
    path = tmp_path / "cloud.parquet"
    io.write(table, path)
    return path
