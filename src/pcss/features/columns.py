"""Feature-table column names: the one place that builds and parses them.

A neighbourhood feature has one column per scale, ``{feature}_{scale}`` (``planarity_r1.5``,
``linearity_k100``, ``omnivariance_m30``), and each scale a ``neighbours_{scale}`` count; a
point feature (``height``, ``range``, ``intensity``) has one column named as the feature. The
scale names are ``Neighbourhood.scales``: ``r{radius}``, ``k{k}``, ``m{m}``; the search distance
of a kNN / minimum-count spec is in the spec (path and metadata), not in the column name.
"""

from __future__ import annotations

import re
from typing import Any, Sequence

from pcss.errors import ConfigError
from pcss.features import registry
from pcss.features.neighbourhoods import Neighbourhood, format_number

_SCALE_RE = re.compile(r"^(?P<feature>.+)_(?P<scale>r\d+(?:\.\d+)?|k\d+|m\d+)$")


def column(feature: str, scale: str | None) -> str:
    """The column of ``feature`` at ``scale`` (point features have no scale)."""
    known = registry.BY_NAME.get(feature)
    if scale is None or (known is not None and known.kind == "point"):
        return feature
    return f"{feature}_{scale}"


def count_column(scale: str) -> str:
    """The neighbour-count column of a scale."""
    return f"neighbours_{scale}"


def split_column(name: str) -> tuple[str, str | None]:
    """``planarity_r1.5`` -> (``planarity``, ``r1.5``); ``height`` -> (``height``, None)."""
    m = _SCALE_RE.match(name)
    return (m["feature"], m["scale"]) if m else (name, None)


def scale_name(scale: Any) -> str:
    """``1``, ``1.0``, ``"1"``, ``"r1"`` -> ``"r1"``; ``"k100"`` / ``"m30"`` pass through."""
    text = str(scale).strip()
    if text[:1] in "rkm" and text[1:2].isdigit():
        return text[0] + (format_number(float(text[1:])) if text[0] == "r" else text[1:])
    try:
        return "r" + format_number(float(text))
    except ValueError:
        raise ConfigError(f"cannot read scale {scale!r}: expected a radius (1.5) or a column "
                          "suffix (r1.5, k100, m30)") from None


def scale_columns(scale: Any, features: Sequence[str]) -> list[str]:
    """The columns of ``features`` (registry names, in that order) at one scale."""
    suffix = scale_name(scale)
    try:
        names = registry.resolve(list(features))
    except ValueError as exc:
        raise ConfigError(f"features: {exc}") from None
    return [column(n, suffix) for n in names]


def spec_columns(spec: Neighbourhood | str, features=None) -> list[str]:
    """What the feature stage writes for ``spec``, in order: the point features, then per scale
    its count and its neighbourhood features (``features``: registry names, default geometric)."""
    spec = Neighbourhood.parse(spec)
    names = registry.resolve(features)
    cols = [n for n in names if registry.BY_NAME[n].kind == "point"]
    nbhd = [n for n in names if registry.BY_NAME[n].kind == "neighbourhood"]
    for scale in spec.scales:
        cols.append(count_column(scale))
        cols.extend(column(n, scale) for n in nbhd)
    return cols


def scale_of(spec: Neighbourhood | str) -> str:
    """The one scale of a single-scale spec (``k100-d0.5`` -> ``k100``, ``r0.5`` -> ``r0.5``)."""
    scales = Neighbourhood.parse(spec).scales
    if len(scales) != 1:
        raise ConfigError(f"neighbourhood {spec} has several scales {list(scales)}: name one")
    return scales[0]


def radius_spec(columns: Sequence[str]) -> list[str]:
    """The radius spec implied by the columns' scale suffixes (``r1``, ``r1.5`` -> ``[r1-1.5]``;
    ``[]`` for point features only). A ``k100`` column does not say its search distance, so
    kNN / minimum-count columns are an error: their spec must be given."""
    scales = {s for _, s in map(split_column, columns) if s}
    other = sorted(s for s in scales if not s.startswith("r"))
    if other:
        raise ValueError(f"cannot infer the neighbourhood of scale(s) {other}: pass neighbourhoods=")
    radii = sorted(float(s[1:]) for s in scales)
    return [str(Neighbourhood.radius(*radii))] if radii else []
