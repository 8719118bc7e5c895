"""canonical.arrow_array / numpy_values: the same arrays as pa.array / to_numpy, without pandas."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pcss.io.canonical import arrow_array, numpy_values

RNG = np.random.default_rng(0)
ARRAYS = {
    "float64": RNG.random(50),
    "float32 with nan": np.array([1.5, np.nan, -np.inf, 0.0], np.float32),
    "uint16": RNG.integers(0, 65535, 40).astype(np.uint16),
    "int8": np.array([-128, 0, 127], np.int8),
    "strided": RNG.random(60)[::3],
    "bool": np.array([True, False, True]),
    "empty": np.empty(0, np.float32),
}


@pytest.mark.parametrize("name", sorted(ARRAYS))
def test_arrow_array_is_pa_array(name):
    values = ARRAYS[name]
    got, want = arrow_array(values), pa.array(values)
    assert got.type == want.type and got.null_count == 0
    assert got.equals(want) or np.array_equal(got.to_numpy(zero_copy_only=False),
                                              want.to_numpy(zero_copy_only=False), equal_nan=True)


def test_arrow_array_refuses_other_byte_orders_as_pa_array_does():
    values = RNG.random(10).astype(">f8")
    for convert in (arrow_array, pa.array):
        with pytest.raises(pa.ArrowNotImplementedError):
            convert(values)


def test_arrow_array_casts_to_the_type_given():
    got = arrow_array(np.array([1, 2, 3], np.uint8), pa.int32())
    assert got.type == pa.int32() and got.to_pylist() == [1, 2, 3]


def test_arrow_array_shares_the_memory_of_a_contiguous_array():
    values = RNG.random(100)
    assert np.shares_memory(numpy_values(arrow_array(values)), values)


@pytest.mark.parametrize("column", [
    pa.chunked_array([pa.array([1.0, 2.0]), pa.array([3.0])]),
    pa.chunked_array([pa.array(np.arange(10, dtype=np.int32))]).slice(3, 4),
    pa.array(np.arange(10, dtype=np.uint8)).slice(2, 5),
    pa.chunked_array([], pa.float32()),
    pa.chunked_array([pa.array([1.0, None])]),
    pa.chunked_array([pa.array([True, False])]),
], ids=["chunks", "sliced chunked", "sliced array", "no chunks", "nulls", "bool"])
def test_numpy_values_is_to_numpy(column):
    got, want = numpy_values(column), column.to_numpy(zero_copy_only=False)
    assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=want.dtype.kind == "f")
