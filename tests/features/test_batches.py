"""feature_batches: compute_features of every spec in batches of input rows, bit for bit; and
their Parquet writer: one row group per batch, the table and metadata of a single write."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pcss.errors import CloudFormatError
from pcss.features.compute import compute_features, feature_batches
from pcss.io import canonical
from pcss.io.parquet import write_feature_batches, write_feature_parquet

SPECS = ["r0.5-1", "k12-d1", "m20-d0.3"]
FEATURES = ["height", "intensity", "planarity", "roughness", "height_difference", "verticality"]


@pytest.fixture(scope="module")
def cloud():
    rng = np.random.default_rng(11)
    n = 1500
    xyz = np.column_stack([rng.uniform(0, 6, n), rng.uniform(0, 6, n), rng.normal(0, 0.1, n)])
    return xyz, rng.uniform(0, 255, n).astype(np.float32)


def _merged(xyz, intensity, specs):
    """What pcss features computed before batches: each spec whole, dict.update in turn."""
    out = {}
    for spec in specs:
        out.update(compute_features(xyz, spec, FEATURES, threads=2, intensity=intensity,
                                    offset=(0.0, 0.0, 10.0)))
    return out


@pytest.mark.parametrize("rows", [1, 97, 700, 1500, 5000])
def test_batches_are_compute_features_bit_for_bit(cloud, rows):
    xyz, intensity = cloud
    want = _merged(xyz, intensity, SPECS)
    parts, done = [], []
    for batch in feature_batches(xyz, SPECS, FEATURES, threads=2, rows=rows, intensity=intensity,
                                 offset=(0.0, 0.0, 10.0), progress=done.append):
        assert list(batch) == list(want)
        parts.append({k: v.copy() for k, v in batch.items()})   # the next batch reuses them
    assert [len(next(iter(p.values()))) for p in parts] == [min(rows, len(xyz) - lo)
                                                           for lo in range(0, len(xyz), rows)]
    assert sum(done) == len(xyz) * len(SPECS)
    for name, values in want.items():
        got = np.concatenate([p[name] for p in parts])
        assert got.dtype == values.dtype and np.array_equal(got.view(np.uint8), values.view(np.uint8)), name


def test_batches_check_their_inputs_before_the_first_batch(cloud):
    xyz, _ = cloud
    with pytest.raises(ValueError, match="intensity"):
        feature_batches(xyz, SPECS, FEATURES)
    with pytest.raises(ValueError, match="NaN"):
        feature_batches(np.array([[0.0, 0.0, np.nan]]), SPECS, ["planarity"])


def test_written_in_batches_reads_as_written_whole(cloud, tmp_path):
    xyz, intensity = cloud
    meta = {"source": "cloud.las", "features": FEATURES}
    whole = _table(_merged(xyz, intensity, SPECS))
    write_feature_parquet(canonical.with_metadata(whole, meta), tmp_path / "whole.parquet")
    batches = feature_batches(xyz, SPECS, FEATURES, threads=2, rows=400, intensity=intensity,
                              offset=(0.0, 0.0, 10.0))
    write_feature_batches(batches, tmp_path / "batches.parquet", meta, len(xyz))
    a, b = pq.read_table(tmp_path / "whole.parquet"), pq.read_table(tmp_path / "batches.parquet")
    assert a.schema.equals(b.schema, check_metadata=True)
    assert canonical.metadata(b) == {**meta, "points": len(xyz)}
    for name in a.column_names:
        assert np.array_equal(a.column(name).to_numpy().view(np.uint8), b.column(name).to_numpy().view(np.uint8))
    assert pq.ParquetFile(tmp_path / "batches.parquet").metadata.num_row_groups == 4


def _table(columns):
    return pa.Table.from_arrays([canonical.arrow_array(v) for v in columns.values()], names=list(columns))


def test_a_failed_batch_write_leaves_no_file(tmp_path):
    def batches():
        yield {"a": np.arange(3, dtype=np.float32)}
        raise RuntimeError("stopped")

    with pytest.raises(RuntimeError, match="stopped"):
        write_feature_batches(batches(), tmp_path / "f.parquet", {}, 6)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="3 rows in the batches, 6 announced"):
        write_feature_batches(iter([{"a": np.arange(3, dtype=np.float32)}]), tmp_path / "f.parquet", {}, 6)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(CloudFormatError, match="non-numeric"):
        write_feature_batches(iter([{"a": np.array(["x"])}]), tmp_path / "f.parquet", {}, 1)
    assert list(tmp_path.iterdir()) == []
