"""The scorer registry: method name -> function(features, classes, **settings) -> Scores."""

from __future__ import annotations

import inspect
from typing import Any, Callable, Mapping, Sequence

from pcss.errors import ConfigError
from pcss.selection.chi2 import chi_squared
from pcss.selection.data import FeatureInput, Scores
from pcss.selection.forest import rf_importance
from pcss.selection.info_gain import info_gain
from pcss.selection.relieff import relieff

SCORERS: dict[str, Callable[..., Scores]] = {
    "ig": info_gain,
    "chi2": chi_squared,
    "relieff": relieff,
    "rf": rf_importance,
}

# Arguments every scorer takes that are not scorer settings.
_COMMON = {"features", "classes", "columns", "ignore_class", "source"}
# scikit-learn's random_state (the forest) takes 0 .. 2**32 - 1; numpy's generators no negative seed
MAX_SEED = 2 ** 32 - 1


def settings_of(method: str) -> dict[str, Any]:
    """The settings a scorer accepts, with their defaults."""
    scorer = _scorer(method)
    return {name: p.default for name, p in inspect.signature(scorer).parameters.items()
            if name not in _COMMON}


def _scorer(method: str) -> Callable[..., Scores]:
    if method not in SCORERS:
        raise ConfigError(f"unknown scoring method {method!r}; known: {sorted(SCORERS)}")
    return SCORERS[method]


def check_settings(method: str, settings: Mapping[str, Any], where: str = "scorers") -> None:
    unknown = sorted(set(settings) - set(settings_of(method)))
    if unknown:
        raise ConfigError(f"{where}/{method}: unknown setting(s) {unknown}; "
                          f"known: {sorted(settings_of(method))}")
    seed = settings.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"{where}/{method}: seed must be a whole number from 0 to {MAX_SEED}, got {seed!r}")


def score(features: FeatureInput, classes: Any, methods: Sequence[str],
          settings: Mapping[str, Mapping[str, Any]] | None = None, *,
          columns: Sequence[str] | None = None, ignore_class: int | None = None,
          source: Any = None) -> dict[str, Scores]:
    """Run several scorers on the same table: method -> Scores, in the order given."""
    settings = settings or {}
    out = {}
    for method in methods:
        options = dict(settings.get(method) or {})
        check_settings(method, options)
        out[method] = _scorer(method)(features, classes, columns=columns, ignore_class=ignore_class,
                                      source=source, **options)
    return out
