"""Figures 4.2-4.4: one bar chart per scorer per dataset, features by descending score,
the selected ones highlighted (orange, as in the thesis), the selection threshold drawn.

Drawn with matplotlib's Agg canvas directly (no pyplot, no global backend switch), so it works
headless and in parallel jobs; every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Sequence

from pcss.io.atomic import atomic_path
from pcss.results.ranking import ranked

SELECTED = "#f28e2b"   # orange: "Selected features are marked as orange"
OTHER = "#4e79a7"
TITLES = {"ig": "Information Gain", "chi2": "Chi²", "relieff": "ReliefF", "rf": "Random forest importance"}
UNITS = {"ig": "information gain (bits)", "chi2": "χ²", "relieff": "ReliefF weight",
         "rf": "mean decrease in impurity"}


def _label(feature: str, suffix: str | None) -> str:
    """Axis label: the bare feature name, without the neighbourhood suffix, words spaced."""
    if suffix and feature.endswith("_" + suffix):
        feature = feature[: -len(suffix) - 1]
    return feature.replace("_", " ")


def ranking_figure(ranked: Sequence[tuple[str, float]], selected: Iterable[str] = (),
                   threshold: float | None = None, title: str = "", suffix: str | None = None,
                   ylabel: str = "importance"):
    """A matplotlib Figure of one ranking (not yet written anywhere)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    chosen = set(selected)
    names = [_label(n, suffix) for n, _ in ranked]
    values = [s for _, s in ranked]
    fig = Figure(figsize=(max(4.0, 0.6 * len(names) + 1.5), 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.bar(range(len(values)), values, color=[SELECTED if n in chosen else OTHER for n, _ in ranked])
    ax.set_xticks(range(len(values)), names, rotation=45, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if threshold is not None:
        ax.axhline(threshold, color="0.3", linestyle="--", linewidth=1, label=f"threshold {threshold:.3g}")
        ax.legend(loc="upper right", frameon=False)
    return fig


def save_figure(fig, path: str | Path, formats: Sequence[str] = ("png", "svg"), dpi: int = 150) -> list[Path]:
    """Write `fig` as path.<format> for each format, each atomically and reproducibly (no date,
    fixed SVG ids), so equal inputs give byte-identical files on any machine."""
    import matplotlib

    written = []
    for fmt in formats:
        target = Path(path).with_suffix("." + fmt)
        meta = {"Date": None} if fmt in ("svg", "pdf") else None
        with atomic_path(target) as tmp, matplotlib.rc_context({"svg.hashsalt": "pcss"}):
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
        written.append(target)
    return written


def write_ranking_figures(rankings: Mapping[str, Mapping[str, float]],
                          selections: Mapping[str, Mapping], out_dir: str | Path, dataset: str, *,
                          suffix: str | None = None, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """One figure per scorer: ``<out_dir>/<dataset>_<method>.<fmt>``; returns the files written.

    `rankings`: method -> {feature: score}; `selections`: method -> a selection as
    ``pcss.results.ranking.read_selections`` gives it (a scorer without one is drawn with
    nothing highlighted and no threshold).
    """
    written = []
    for method, scores in rankings.items():
        sel = selections.get(method)
        order = sel["ranked"] if sel is not None else ranked(scores)
        fig = ranking_figure(order, sel["selected"] if sel else (), sel["threshold"] if sel else None,
                             f"{dataset}: {TITLES.get(method, method)}", suffix,
                             UNITS.get(method, "importance"))
        written += save_figure(fig, Path(out_dir) / f"{dataset}_{method}", formats)
    return written
