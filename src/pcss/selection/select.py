"""Choosing features from sorted scores (thesis section 4.5.1).

The thesis sorts the importances and cuts at "specific breakpoints", a subjective threshold
per scorer and dataset. Three modes make such a cut reproducible from config:

``threshold``    keep every feature scoring above ``threshold`` (or above
                 ``fraction`` x the best score, for statistics such as Chi² whose scale
                 grows with the number of points);
``top_k``        keep the ``k`` best (the thesis's own counts are written this way);
``largest_gap``  cut where the drop between consecutive sorted scores is largest, keeping
                 between ``min_features`` and ``max_features`` features (a lone dominant
                 feature, such as Toronto-3D's height difference under ReliefF, would
                 otherwise make a cut after one feature).

Each selection carries the threshold to draw in a figure: the given one, or the midpoint
between the last kept and the first dropped score.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pcss.errors import ConfigError
from pcss.results.ranking import ranked
from pcss.selection.data import Scores

MODES = ("threshold", "top_k", "largest_gap")


@dataclass(frozen=True)
class Selection:
    method: str                             # the scorer
    mode: str
    ranked: tuple[tuple[str, float], ...]   # every feature, descending score
    selected: tuple[str, ...]               # kept features, descending score
    threshold: float | None                 # the cut as a score value (None: nothing dropped)

    def as_dict(self) -> dict[str, Any]:
        return {"method": self.method, "mode": self.mode, "selected": list(self.selected),
                "threshold": self.threshold, "ranked": [[n, s] for n, s in self.ranked]}


def ranked_scores(scores: Scores | Mapping[str, float]) -> list[tuple[str, float]]:
    return ranked(scores.scores if isinstance(scores, Scores) else scores)


def _midpoint(ranked: list[tuple[str, float]], kept: int) -> float | None:
    if kept >= len(ranked):
        return None
    if kept == 0:
        return ranked[0][1]
    return (ranked[kept - 1][1] + ranked[kept][1]) / 2.0


def _largest_gap(values: list[float], low: int, high: int) -> int:
    """How many to keep: the k in [low, high] with the largest values[k-1] - values[k]."""
    if high >= len(values):
        high = len(values) - 1
    if high < low:
        return min(low, len(values))
    gaps = {k: values[k - 1] - values[k] for k in range(low, high + 1)}
    # The first largest gap: fewest features among equally good cuts.
    return max(gaps, key=lambda k: (gaps[k], -k))


def select(scores: Scores | Mapping[str, float], mode: str = "top_k", *, method: str | None = None,
           threshold: float | None = None, fraction: float | None = None, k: int | None = None,
           min_features: int = 1, max_features: int | None = None) -> Selection:
    """Keep features by `mode` (see the module docstring); raise ConfigError on bad settings."""
    ranked = ranked_scores(scores)
    values = [s for _, s in ranked]
    name = method or (scores.method if isinstance(scores, Scores) else "scores")
    if mode == "top_k":
        if k is None or k < 1:
            raise ConfigError(f"selection/{name}: top_k needs k >= 1, got {k}")
        kept, cut = min(k, len(ranked)), None
    elif mode == "threshold":
        if (threshold is None) == (fraction is None):
            raise ConfigError(f"selection/{name}: threshold mode needs exactly one of threshold, fraction")
        cut = threshold if threshold is not None else fraction * values[0]
        kept = sum(v > cut for v in values)
    elif mode == "largest_gap":
        kept, cut = _largest_gap(values, max(min_features, 1), max_features or len(values) - 1), None
    else:
        raise ConfigError(f"selection/{name}: unknown mode {mode!r}; known: {MODES}")
    cut = _midpoint(ranked, kept) if cut is None else cut
    return Selection(name, mode, tuple(ranked), tuple(n for n, _ in ranked[:kept]), cut)
