"""Neighbourhood specs: the strings used in paths read back to the same spec."""

import pytest

from pcss.features import Neighbourhood, column_names
from pcss.features.neighbourhoods import format_number


@pytest.mark.parametrize("text, kind, radii, count, scales", [
    ("r0.5", "radius", (0.5,), None, ("r0.5",)),
    ("r0.5-1-1.5-2-3", "radius", (0.5, 1.0, 1.5, 2.0, 3.0), None,
     ("r0.5", "r1", "r1.5", "r2", "r3")),
    ("k100-d0.5", "knn", (0.5,), 100, ("k100",)),
    ("m30-d0.5", "min", (0.5,), 30, ("m30",)),
])
def test_parse_and_format_round_trip(text, kind, radii, count, scales):
    spec = Neighbourhood.parse(text)
    assert (spec.kind, spec.radii, spec.count, spec.scales) == (kind, radii, count, scales)
    assert str(spec) == text
    assert Neighbourhood.parse(str(spec)) == spec
    assert Neighbourhood.parse(spec) is spec


def test_constructors_sort_radii_and_match_strings():
    assert Neighbourhood.radius(3, 1, 0.5) == Neighbourhood.parse("r0.5-1-3")
    assert Neighbourhood.radius([1.0, 2.0]) == Neighbourhood.parse("r1-2")
    assert Neighbourhood.knn(100, 0.5) == Neighbourhood.parse("k100-d0.5")
    assert Neighbourhood.min_count(50, 0.5) == Neighbourhood.parse("m50-d0.5")
    assert str(Neighbourhood.radius(2.0, 0.25)) == "r0.25-2"


def test_number_format_is_compact():
    assert [format_number(v) for v in (0.5, 1.0, 1.5, 10.0, 0.125)] == ["0.5", "1", "1.5", "10",
                                                                          "0.125"]


@pytest.mark.parametrize("bad", ["", "r", "r-1", "r0", "r1-1", "k0-d0.5", "k10", "m5-d",
                                 "x3", "r1,2", "k10-d0", "r0.5 1"])
def test_bad_specs_are_rejected_with_a_message(bad):
    with pytest.raises(ValueError):
        Neighbourhood.parse(bad)


def test_column_names_group_by_scale():
    cols = column_names("r0.5-1", ["height", "planarity", "roughness"])
    assert cols == ["height", "neighbours_r0.5", "planarity_r0.5", "roughness_r0.5",
                    "neighbours_r1", "planarity_r1", "roughness_r1"]
    assert column_names("k100-d0.5", ["linearity"]) == ["neighbours_k100", "linearity_k100"]
    assert column_names("m30-d0.5", ["scattering"]) == ["neighbours_m30", "sphericity_m30"]
