"""A RandLA-Net sidecar's voting threshold is bounded below (issue 24): at 1e-300 the test pass
ended before its first patch (every possibility starts below 0.001) and prediction failed later
with an error about the output file. The points config has the same bound, so that no config
trains a model pcss refuses."""

from __future__ import annotations

import pytest

from pcss.errors import ConfigError
from pcss.schema import load_schema, validate_against


def _threshold(schema: str) -> dict:
    return load_schema(schema)["properties"]["sampling"]["properties"]["threshold"]


@pytest.mark.parametrize("value", [1e-300, 0.0, 0.0009])
def test_a_threshold_below_the_first_possibilities_is_refused(value):
    from pcss.points.sampling import INITIAL_POSSIBILITY

    bound = _threshold("point_model")
    assert bound["minimum"] >= INITIAL_POSSIBILITY
    with pytest.raises(ConfigError, match="sampling/threshold"):
        validate_against({"type": "object", "properties": {"sampling": {
            "type": "object", "properties": {"threshold": bound}}}}, {"sampling": {"threshold": value}},
            "edited.json", strict=True)


def test_the_points_config_cannot_train_a_model_the_loader_refuses():
    config, sidecar = _threshold("points"), _threshold("point_model")
    assert {k: config.get(k) for k in ("minimum", "exclusiveMinimum", "maximum")} == \
        {k: sidecar.get(k) for k in ("minimum", "exclusiveMinimum", "maximum")}
