"""The Chapter 4 report of one dataset: Tables 4.1-4.6 and Figures 4.5-4.10 (thesis section 4.5).

Inputs are result documents only: the points stage's metrics documents, one per (dataset,
subset, network) (run keys: ``stage`` points, ``method`` the network id, e.g. ``randlanet``,
``variant`` the feature subset, T1..T10 / S1..S5 / P1..P10 or any other name), and one render
per document: an ``.npz`` (no pickles) of ``xyz`` (M, 3) test points, ``truth`` and ``pred``
(M,) class ids (-1 unlabelled) and ``class_names``. Nothing here knows a network.

A dataset's tables take a thesis layout (``LAYOUTS``): per network its class table and its
qualitative figure, Toronto-3D's (RandLA-Net Table 4.1 / Figure 4.5, SPG 4.2 / 4.6),
SZTAKI-CityMLS's (4.3 / 4.7, 4.4 / 4.8) or Paris's (4.5 / 4.9, 4.6 / 4.10); any other dataset
(the demo's synthetic street) takes Toronto-3D's. Each table has one row per subset (the
published subsets first, in the thesis's order, then the run's others), per class the run's
IoU beside the published one, then mIoU and M.A. (mean accuracy, i.e. mean recall) likewise and
the run's OA (and, for a superpoint network, the partition's oracle OA: what a perfect
classifier of its superpoints would score); a subset without a document reads "not run" in
every run cell. A network of the
layout with no documents at all (SPG, until the points stage has it) gets the published table
with "not run" beside it and no figure; the same code fills it once its documents appear.
Documents of a method outside the layout get an unnumbered table and figure of their own.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from pcss.report.clouds import cloud_figure, letter
from pcss.report.figures import write_figure
from pcss.report.tables import REFERENCE_DIR, to_markdown, write_table
from pcss.results.metrics import read_metrics
from pcss.results.run import run_of

# The thesis's networks: method id -> column head as printed.
NETWORKS = {"randlanet": "RandLA-Net", "spg": "SPG"}
# Thesis layout -> its name and, per network, (class table, qualitative figure).
LAYOUTS: dict[str, dict[str, Any]] = {
    "toronto3d": {"name": "Toronto-3D", "networks": {"randlanet": ("4.1", "4.5"), "spg": ("4.2", "4.6")}},
    "sztaki_citymls": {"name": "SZTAKI-CityMLS",
                       "networks": {"randlanet": ("4.3", "4.7"), "spg": ("4.4", "4.8")}},
    "paris_carla3d": {"name": "Paris", "networks": {"randlanet": ("4.5", "4.9"), "spg": ("4.6", "4.10")}},
}
DEFAULT_LAYOUT = "toronto3d"   # other datasets (the demo's synthetic street): Toronto-3D's
SUMMARY = ("mIoU", "M.A.")     # the printed summary columns, after the classes
NOT_RUN = "not run"
# A superpoint network's (SPG's) upper bound: every point labelled with its superpoint's majority
# class, the OA of a perfect classifier of those superpoints (its documents' test_pass/oracle_oa)
ORACLE = "oracle OA"
MAX_PANEL_POINTS = 100_000


def layout_for(dataset: str) -> str:
    """The thesis layout of a dataset: its own where the thesis has one, Toronto-3D's otherwise."""
    return dataset if dataset in LAYOUTS else DEFAULT_LAYOUT


def load_reference(table: str, reference_dir: str | Path = REFERENCE_DIR) -> pd.DataFrame:
    """A Chapter 4 table's published values: rows the subsets (T1..), columns classes, mIoU, M.A."""
    path = Path(reference_dir) / f"table_{table.replace('.', '_')}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"reference table {table} not found at {path}")
    df = pd.read_csv(path, comment="#", dtype=str)
    df = df.set_index(df.columns[0])
    return df.apply(pd.to_numeric)


def subset_key(name: str) -> tuple:
    """Sort key of subset names: T2 < T10 (the number within its prefix), then by name."""
    m = re.match(r"^(.*?)(\d+)$", name)
    return (m[1], int(m[2]), "") if m else (name, -1, name)


def _pct(v) -> float:
    return np.nan if v is None else 100.0 * float(v)


def _runs(docs: Sequence[Mapping[str, Any]], network: str, split: str) -> dict[str, Mapping[str, Any]]:
    """subset -> the network's metrics document on ``split`` (the experiment's default setting)."""
    out: dict[str, Mapping[str, Any]] = {}
    for d in docs:
        run = run_of(d, "metrics document")
        if run["method"] != network or run.get("split", split) != split or run.get("setting") is not None:
            continue
        if run["variant"] in out:
            raise ValueError(f"two metrics documents of {network} on subset {run['variant']} "
                             f"({run['dataset']}, {split})")
        out[run["variant"]] = d
    return out


def _classes(docs: Sequence[Mapping[str, Any]], ref: pd.DataFrame | None) -> list[str]:
    """The documents' classes in their order, then the published classes none of them has."""
    names = [str(c) for d in docs for c in (d.get("class_names") or d.get("per_class") or [])]
    printed = [c for c in (ref.columns if ref is not None else []) if c not in SUMMARY]
    return list(dict.fromkeys([*names, *printed]))


def class_table(docs: Sequence[Mapping[str, Any]], network: str, table: str | None,
                split: str = "test") -> pd.DataFrame:
    """One network's class table (Tables 4.1-4.6): rows the subsets, ``run | thesis`` columns.

    Columns ``(class, run)``, ``(class, thesis)`` per class (every class of ``docs``, any
    network, then the published ones no document has), then ``mIoU`` and ``M.A.`` likewise and
    ``(OA, run)``; values in %, run values to 0.1 as printed, published values as printed. A
    published value shows only under a class of the same name. Rows: the published subsets in
    order, then the subsets only run. Run cells of a subset with no document hold "not run";
    a score undefined in a document (class absent from truth and prediction) is NaN.
    ``table`` None: no published table (an unnumbered method): thesis columns stay empty.
    """
    ref = load_reference(table) if table else None
    runs = _runs(docs, network, split)
    classes = _classes(docs, ref)
    published = list(ref.index) if ref is not None else []
    rows = list(dict.fromkeys([*published, *sorted(runs, key=subset_key)]))
    columns = [*classes, *SUMMARY]
    data: dict[tuple[str, str], list] = {}
    for col in columns:
        data[(col, "run")] = [_run_value(runs.get(r), col) for r in rows]
        data[(col, "thesis")] = [ref.at[r, col] if ref is not None and r in ref.index and col in ref.columns
                                 else np.nan for r in rows]
    data[("OA", "run")] = [_run_value(runs.get(r), "OA") for r in rows]
    if any(_oracle(d) is not None for d in runs.values()):     # a superpoint network's upper bound
        data[(ORACLE, "run")] = [NOT_RUN if r not in runs else round(_pct(_oracle(runs[r])), 1) for r in rows]
    df = pd.DataFrame(data, index=pd.Index(rows, name="subset"), dtype=object)
    df.columns = pd.MultiIndex.from_tuples(df.columns, names=["class", "value"])
    return df


def _oracle(doc: Mapping[str, Any]):
    """The partition's oracle OA of a superpoint network's run (None for other networks)."""
    return (doc.get("test_pass") or {}).get("oracle_oa")


def _run_value(doc: Mapping[str, Any] | None, column: str):
    if doc is None:
        return NOT_RUN
    if column == "mIoU":
        v = doc.get("mean_iou")
    elif column == "M.A.":
        v = doc.get("mean_accuracy")
    elif column == "OA":
        v = doc.get("overall_accuracy")
    else:
        v = (doc.get("per_class") or {}).get(column, {}).get("iou")
    return round(_pct(v), 1)


def not_run(df: pd.DataFrame) -> list[str]:
    """The subsets of a class table without a run."""
    return [r for r in df.index if df.at[r, ("mIoU", "run")] == NOT_RUN]


def display_table(df: pd.DataFrame) -> pd.DataFrame:
    """A class table as the writers print it: every number with two decimals (published values
    such as 7.95 keep theirs), "not run" as is, NaN left for each format's empty mark."""
    def cell(v):
        if isinstance(v, str) or v is None or (isinstance(v, float) and np.isnan(v)):
            return v
        return f"{float(v):.2f}"
    return df.apply(lambda col: col.map(cell))


# --------------------------------------------------------------------------- figures

def read_render(path: str | Path) -> dict[str, np.ndarray]:
    """A render file: xyz (M, 3), truth and pred (M,) int, class_names (str); ValueError naming it."""
    with np.load(path, allow_pickle=False) as z:
        missing = [k for k in ("xyz", "truth", "pred", "class_names") if k not in z.files]
        if missing:
            raise ValueError(f"{path}: render lacks {missing}")
        out = {"xyz": np.asarray(z["xyz"], np.float64), "truth": np.asarray(z["truth"], np.int64),
               "pred": np.asarray(z["pred"], np.int64), "class_names": [str(n) for n in z["class_names"]]}
    n = len(out["xyz"])
    if out["xyz"].ndim != 2 or out["xyz"].shape[1] < 2 or out["truth"].shape != (n,) or out["pred"].shape != (n,):
        raise ValueError(f"{path}: xyz {out['xyz'].shape}, truth {out['truth'].shape}, pred "
                         f"{out['pred'].shape} do not describe the same points")
    return out


def _remap(ids: np.ndarray, names: Sequence[str], into: Sequence[str]) -> np.ndarray:
    """Class ids over ``names`` as ids over ``into`` (by name); anything else -1."""
    lut = np.array([list(into).index(n) for n in names] + [-1], np.int64)
    return lut[np.where((ids < 0) | (ids >= len(names)), len(names), ids)]


def qualitative_figure(panels: Sequence[tuple[str, np.ndarray, np.ndarray]], class_names: Sequence[str],
                       *, max_points: int | None = MAX_PANEL_POINTS, ncols: int = 4, seed: int = 0,
                       title: str = ""):
    """Top views by class in a grid of at most ``ncols`` columns (Figures 4.5-4.10): each panel
    ``(title, xyz, ids)`` with its own points (renders of different subsets may hold different
    subsamples); ids outside 0..C-1 (-1: unlabelled) drawn light grey. The first panel's points
    (the ground truth) set the window every panel shows (``clouds.cloud_figure``)."""
    return cloud_figure(panels, class_names, max_points=max_points, seed=seed, title=title,
                        max_columns=ncols)


def subset_panels(renders: Sequence[tuple[str, Mapping[str, Any]]]) -> tuple[list, list[str]]:
    """(a) ground truth (the first render's), then (b), (c), ... one prediction per subset, and
    the class names (every render's, in order; ids remapped by name)."""
    names = list(dict.fromkeys(n for _, r in renders for n in r["class_names"]))
    first = renders[0][1]
    panels = [("(a) ground truth", first["xyz"], _remap(first["truth"], first["class_names"], names))]
    for i, (subset, r) in enumerate(renders, start=1):
        panels.append((f"({letter(i)}) {subset}", r["xyz"], _remap(r["pred"], r["class_names"], names)))
    return panels, names


# --------------------------------------------------------------------------- the whole report

def _pair_renders(metrics: Sequence[str | Path], renders) -> dict[str, Path]:
    """metrics path -> its render: ``renders`` a sequence in the order of ``metrics`` (or empty:
    no figures) or a mapping metrics path -> render path."""
    if isinstance(renders, Mapping):
        return {str(k): Path(v) for k, v in renders.items()}
    renders = list(renders or [])
    if renders and len(renders) != len(metrics):
        raise ValueError(f"{len(renders)} renders for {len(metrics)} metrics documents (one each, "
                         "in the same order)")
    return {str(m): Path(r) for m, r in zip(metrics, renders)}


def write_chapter4(out_dir: str | Path, *, metrics: Sequence[str | Path],
                   renders: Sequence[str | Path] | Mapping[str, str | Path] = (),
                   layout: str | None = None, dataset: str, split: str = "test",
                   max_points: int | None = MAX_PANEL_POINTS) -> list[Path]:
    """Every Chapter 4 table and figure of one dataset into ``out_dir``, ``index.md`` last.

    Per network of the layout: its class table (csv, md, tex) and, where it has renders, its
    qualitative figure (png, svg); then the same, unnumbered, for any other method of the
    documents. ``layout`` None: ``layout_for(dataset)``. Returns the files written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    layout = layout or layout_for(dataset)
    if layout not in LAYOUTS:
        raise ValueError(f"unknown Chapter 4 layout {layout!r}; known: {sorted(LAYOUTS)}")
    spec = LAYOUTS[layout]
    paths = [str(p) for p in metrics]
    docs = [read_metrics(p) for p in paths]
    pairs = _pair_renders(paths, renders)
    labels = {run_of(d)["method"]: run_of(d)["method_label"] for d in docs}
    numbered = dict(spec["networks"])
    others = sorted(m for m in labels if m not in numbered)
    written: list[Path] = []
    sections = [f"# Chapter 4, {dataset} (thesis layout: {spec['name']})\n",
                "IoU per class, mIoU and M.A. (mean accuracy) in % on the test points, beside the "
                "published values; OA for the runs. Rows are the feature subsets.\n"]
    for network in [*numbered, *others]:
        label = labels.get(network) or NETWORKS.get(network, network)
        table, figure = numbered.get(network, (None, None))
        df = class_table(docs, network, table, split)
        stem = f"table_{table.replace('.', '_')}" if table else f"table_{network}"
        title = (f"Table {table}: " if table else "") + f"class-based results of {label} on the subsets of {dataset} (%)"
        shown = display_table(df)
        written += write_table(shown, out_dir / stem, title)
        missing = not_run(df)
        note = (f"{label}: {NOT_RUN} (no documents)" if len(missing) == len(df)
                else f"{NOT_RUN}: {', '.join(missing)}" if missing else "")
        sections.append(to_markdown(shown, title) + (f"\n{note}\n" if note else ""))
        fig_name = f"figure_{figure.replace('.', '_')}" if figure else f"figure_{network}"
        figs = _network_figure(out_dir / fig_name, df, docs, paths, pairs, network, label, figure,
                               dataset, max_points)
        written += figs
        fig_head = f"Figure {figure}" if figure else f"Figure ({label})"
        sections.append(f"{fig_head}: " + (", ".join(f"[{p.name}]({p.name})" for p in figs) if figs
                                            else f"{NOT_RUN} (no renders)") + "\n")
    from pcss.io.atomic import atomic_path

    sections.append("Files: " + ", ".join(f"[{p.name}]({p.name})" for p in written) + "\n")
    index = out_dir / "index.md"
    with atomic_path(index) as tmp:
        tmp.write_text("\n".join(sections))
    return [*written, index]


def _network_figure(stem: Path, df, docs, paths, pairs, network, label, figure, dataset,
                    max_points) -> list[Path]:
    by_subset = {}
    for path, d in zip(paths, docs):
        run = run_of(d)
        if run["method"] == network and path in pairs and run["variant"] in df.index \
                and df.at[run["variant"], ("mIoU", "run")] != NOT_RUN:
            by_subset[run["variant"]] = pairs[path]
    ordered = [(s, read_render(by_subset[s])) for s in df.index if s in by_subset]
    if not ordered:
        return []
    panels, names = subset_panels(ordered)
    head = f"Figure {figure}: " if figure else ""
    fig = qualitative_figure(panels, names, max_points=max_points,
                             title=f"{head}qualitative results of {label}, {dataset} test points (top view)")
    return write_figure(fig, stem)
