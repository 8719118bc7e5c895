"""The Chapter 3 report of one dataset: Tables 3.1-3.8, Figures 3.6-3.9, training histories.

Inputs are result documents only: the range stage's metrics documents (run keys: ``stage``
range, ``method`` the network, ``variant`` the setting ``w<width>-m<segment>-<bands>``), the
training histories (``pcss-train-history``) and the figure frames the evaluation kept (an
``.npz`` of label images and points). Nothing here imports a network.

A dataset's tables take a thesis layout: SemanticPOSS's (Tables 3.1, 3.3, 3.5, 3.7) or
RELLIS-3D's (3.2, 3.4, 3.6, 3.8). Each factor's table holds the runs of that factor's sweep
(the other two factors at the default setting), mIoU in % on points, ``run | thesis | diff`` per
network; networks not run show the published value and "not run". The per-class table lists
the default setting's IoU per class and network, the published rows beside them. A column is a
(network, label) pair: a variant of a network (a second label, e.g. "SqueezeSegV2 + CRF") gets a
column of its own beside it, its "thesis" the network's published value. Every caption says
whether SqueezeSegV2 ran with its recurrent CRF, as the models' sidecars record it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from pcss.report.clouds import (FONT, GAP, HEAD, IGNORED_COLOUR, PAGE_WIDTH, class_colours, class_legend,
                                head_height, lettered, page_figure, suptitle)
from pcss.report.figures import _figure, topdown_figure, write_figure
from pcss.report.tables import REFERENCE_DIR, to_markdown, write_table
from pcss.results.metrics import read_metrics
from pcss.results.run import run_of

# Thesis layout -> (factor -> table id), the per-class table.
LAYOUTS = {
    "semanticposs": {"width": "3.1", "segment": "3.3", "bands": "3.5", "classes": "3.7",
                     "figures": ("3.6", "3.7"), "name": "SemanticPOSS"},
    "rellis3d": {"width": "3.2", "segment": "3.4", "bands": "3.6", "classes": "3.8",
                 "figures": ("3.8", "3.9"), "name": "RELLIS-3D"},
}
FACTOR_TITLES = {"width": "image size", "segment": "segment size (minimum points)", "bands": "bands"}
FACTOR_INDEX = {"width": "resolution", "segment": "min_points", "bands": "bands"}
# Column heads as printed -> network id
THESIS_NETWORKS = {"U-Net": "unet", "SegNet": "segnet", "SqueezeSegV2": "squeezesegv2",
                   "PointSeg": "pointseg", "SalsaNext": "salsanext", "SegUNet3D": "segunet3d"}
# Figures 3.6-3.9's panel order: (a) ground truth, then (b)-(g)
FIGURE_ORDER = ("segunet3d", "segnet", "unet", "squeezesegv2", "pointseg", "salsanext")
BAND_ROWS = {"xyz": "W/o Features", "features": "With Features"}
SETTING = re.compile(r"^w(?P<width>\d+)-m(?P<segment>\d+)-(?P<bands>.+)$")
NOT_RUN = "not run"


def parse_setting(name: str) -> dict[str, Any]:
    """``w1024-m50-features`` -> {width: 1024, segment: 50, bands: "features"}."""
    m = SETTING.match(name)
    if not m:
        raise ValueError(f"not a range setting id: {name!r}")
    return {"width": int(m["width"]), "segment": int(m["segment"]), "bands": m["bands"]}


def load_reference(table: str, reference_dir: str | Path = REFERENCE_DIR) -> pd.DataFrame:
    """A Chapter 3 table's published values, indexed by its first column (as text)."""
    path = Path(reference_dir) / f"table_{table.replace('.', '_')}.csv"
    df = pd.read_csv(path, comment="#", dtype=str)
    df = df.set_index(df.columns[0])
    return df.apply(pd.to_numeric)


def _row_key(factor: str, value: Any) -> str:
    if factor == "width":
        return f"64x{value}"
    return str(value)


def _pct(v) -> float:
    return np.nan if v is None else 100.0 * float(v)


def factor_table(metrics: Sequence[Mapping[str, Any]], factor: str, default: str, table: str) -> pd.DataFrame:
    """One factor's sweep (Tables 3.1-3.6): rows its values, ``run | thesis | diff`` per network."""
    ref = load_reference(table)
    base = parse_setting(default)
    runs: dict[tuple[str, tuple[str, str]], float] = {}
    for m in metrics:
        run = run_of(m, "metrics document")
        s = parse_setting(run["variant"])
        if any(s[f] != base[f] for f in s if f != factor):
            continue
        runs[(_row_key(factor, s[factor]), _column(run))] = _pct(m.get("mean_iou"))
    ref_cols = {THESIS_NETWORKS.get(c, c.lower()): c for c in ref.columns}
    ran = sorted({col for _, col in runs})
    # the thesis's order, each network's runs (its variants) side by side, or its published column
    columns = [col for net in dict.fromkeys([*ref_cols, *(n for n, _ in ran)])
               for col in [c for c in ran if c[0] == net] or [(net, ref_cols.get(net, net))]]
    rows = list(dict.fromkeys([*ref.index, *(r for r, _ in runs)]))
    data = {}
    for net, label in columns:
        thesis = [ref.at[r, ref_cols[net]] if net in ref_cols and r in ref.index else np.nan for r in rows]
        mine = [runs.get((r, (net, label)), np.nan) for r in rows]
        data[(label, "run")] = mine
        data[(label, "thesis")] = thesis
        data[(label, "diff")] = np.subtract(mine, np.asarray(thesis, float))
    index = [BAND_ROWS.get(r, r) if factor == "bands" else r for r in rows]
    df = pd.DataFrame(data, index=pd.Index(index, name=FACTOR_INDEX[factor]))
    df.columns = pd.MultiIndex.from_tuples(df.columns, names=["network", "value"])
    return df.astype(float).round(1)


def _column(run: Mapping[str, Any]) -> tuple[str, str]:
    """A run's table column: its network and label (two labels of one network are its variants)."""
    return run["method"], run["method_label"]


def class_table(metrics: Sequence[Mapping[str, Any]], default: str, table: str) -> pd.DataFrame:
    """Per-class IoU and mIoU (%) of the default setting (Tables 3.7 / 3.8), the thesis's rows beside.

    Columns are the run's classes (the thesis's where nothing ran): a published value shows only
    under a class of the same name, so a stand-in dataset's table keeps its own classes and the
    thesis's mIoU column."""
    ref = load_reference(table)
    rows = []
    for m in sorted(metrics, key=lambda d: _column(run_of(d))):
        run = run_of(m, "metrics document")
        if run["variant"] != default:
            continue
        row = {name: _pct(pc.get("iou")) for name, pc in m["per_class"].items()}
        row["mIoU"] = _pct(m.get("mean_iou"))
        rows.append(((run["method_label"], "run"), row))
    classes = list(dict.fromkeys(c for _, r in rows for c in r if c != "mIoU")) or \
        [c for c in ref.columns if c != "mIoU"]
    for method, values in ref.iterrows():
        rows.append(((method, "thesis"), values.to_dict()))
    index = pd.MultiIndex.from_tuples([k for k, _ in rows], names=["network", "value"])
    df = pd.DataFrame([r for _, r in rows], index=index, columns=[*classes, "mIoU"])
    return df.astype(float).round(1)


def not_run_note(df: pd.DataFrame) -> str:
    """The networks whose every run cell is empty: shown with the published value only."""
    missing = [net for net in df.columns.get_level_values(0).unique()
               if (net, "run") in df.columns and df[(net, "run")].isna().all()]
    return f"{NOT_RUN}: {', '.join(missing)}" if missing else ""


# Why each SqueezeSegV2 setting: the thesis ran MATLAB (section 3.5), whose squeezesegv2Layers
# builds no CRF; the original code always applies it (config/thesis.yaml gives the evidence).
CRF_REASONS = {False: "as the thesis did (it ran MATLAB, section 3.5, whose squeezesegv2Layers builds none)",
               True: "as the original code does, unlike the thesis (section 3.5)"}


def crf_note(metrics: Sequence[Mapping[str, Any]]) -> str:
    """One sentence: whether each SqueezeSegV2 column ran with its recurrent CRF, and why, read
    from the models' sidecars in the metrics documents ("" where none records an architecture)."""
    crf: dict[str, bool] = {}
    for m in sorted(metrics, key=lambda d: _column(run_of(d))):
        run = run_of(m, "metrics document")
        arch = ((m.get("config") or {}).get("sidecar") or {}).get("architecture")
        if arch and arch.get("network") == "squeezesegv2":
            crf.setdefault(run["method_label"], bool(arch.get("crf", False)))   # off unless set (range schema)
    parts = [f"{label} ran {'with' if on else 'without'} its recurrent CRF, {CRF_REASONS[on]}"
             for label, on in crf.items()]
    return "; ".join(parts) + "." if parts else ""


# --------------------------------------------------------------------------- figures

def history_figure(histories: Sequence[tuple[str, Mapping[str, Any]]], title: str = ""):
    """Training loss and validation mIoU per epoch, one line per (network, setting)."""
    fig = _figure(10, 3.6)
    ax_loss, ax_miou = fig.subplots(1, 2)
    for label, hist in histories:
        epochs = [e["epoch"] for e in hist["epochs"]]
        ax_loss.plot(epochs, [e["train_loss"] for e in hist["epochs"]], marker=".", label=label)
        miou = [e.get("val_miou") for e in hist["epochs"]]
        if any(v is not None for v in miou):
            ax_miou.plot(epochs, [np.nan if v is None else 100 * v for v in miou], marker=".", label=label)
    ax_loss.set(xlabel="epoch", ylabel="training loss", title="loss")
    ax_miou.set(xlabel="epoch", ylabel="validation mIoU (%)", title="validation mIoU (pixels)")
    ax_loss.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def _colour_image(ids: np.ndarray, colours: np.ndarray) -> np.ndarray:
    from matplotlib.colors import to_rgb

    table = np.array([to_rgb(c) for c in colours])
    idx = np.where((ids < 0) | (ids >= len(colours) - 1), len(colours) - 1, ids)
    return table[idx]


def strips_figure(truth: np.ndarray, predictions: Sequence[tuple[str, np.ndarray]], class_names: Sequence[str],
                  range_image: np.ndarray | None = None, title: str = ""):
    """Range images (Figures 3.6 / 3.8), one per row at the image's own aspect (square pixels):
    (a) ground truth, (b), (c)... each network's prediction, then the input's range, unlettered
    (the thesis shows none). Drawn at the page's width, narrower where the rows would not fit
    one page."""
    colours = np.array(class_colours(class_names) + [IGNORED_COLOUR])
    titles = lettered(["ground truth", *(name for name, _ in predictions)])
    panels = [*zip(titles, [truth, *(ids for _, ids in predictions)])]
    panels += [("range (input; dark near, bright far)", None)] if range_image is not None else []
    h, w = truth.shape
    row = (PAGE_WIDTH - 0.1) * h / max(w, 1) + HEAD + GAP
    fig = page_figure(len(panels) * row + head_height(title, class_names))
    axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
    for ax, (name, ids) in zip(axes, panels):
        if ids is None:
            ax.imshow(np.where(range_image > 0, range_image, np.nan), cmap="viridis", aspect="equal",
                      interpolation="nearest")
        else:
            ax.imshow(_colour_image(np.asarray(ids), colours), aspect="equal", interpolation="nearest")
        ax.set_title(name, fontsize=FONT + 1, loc="left")
        ax.set_xticks([])
        ax.set_yticks([])
    class_legend(fig, class_names, colours)
    suptitle(fig, title)
    return fig


def points_figure(xyz: np.ndarray, truth: np.ndarray, predictions: Sequence[tuple[str, np.ndarray]],
                  class_names: Sequence[str], title: str = ""):
    """Top view of one frame's points by class (Figures 3.7 / 3.9): (a) ground truth, then
    each network, in a grid of at most four per row."""
    return topdown_figure(xyz, truth, predictions, class_names, max_points=200_000, title=title, area="frame")


# --------------------------------------------------------------------------- the whole report

def _read_frames(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    with np.load(path, allow_pickle=False) as z:
        for key in z.files:
            if "/" in key:
                frame, name = key.split("/", 1)
                out.setdefault(frame, {})[name] = z[key]
    return out


def write_chapter3(out_dir: str | Path, *, metrics: Sequence[str | Path], histories: Sequence[str | Path],
                   frames: Sequence[str | Path], layout: str, default_setting: str, dataset: str) -> list[Path]:
    """Every table and figure of one dataset into ``out_dir``, an ``index.md`` listing them last."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    spec = LAYOUTS[layout]
    docs = [read_metrics(p) for p in metrics]
    written: list[Path] = []
    crf = f". {note}" if (note := crf_note(docs)) else ""     # every table's caption ends with it
    sections = [f"# Chapter 3, {dataset} (thesis layout: {spec['name']})\n",
                f"Default setting: `{default_setting}`. mIoU in % on points (one confusion matrix over "
                "the test split), beside the published values.\n"]
    for factor in ("width", "segment", "bands"):
        table = spec[factor]
        df = factor_table(docs, factor, default_setting, table)
        title = f"Table {table}: mIoU (%) by {FACTOR_TITLES[factor]}, {dataset}{crf}"
        written += write_table(df, out_dir / f"table_{table.replace('.', '_')}", title)
        missing = not_run_note(df)
        sections.append(to_markdown(df, title) + (f"\n{missing}\n" if missing else ""))
    table = spec["classes"]
    df = class_table(docs, default_setting, table)
    title = f"Table {table}: IoU per class (%) at {default_setting}, {dataset}{crf}"
    written += write_table(df, out_dir / f"table_{table.replace('.', '_')}", title)
    sections.append(to_markdown(df, title))
    written += _history_figure(out_dir, histories, dataset)
    # figure frames are named by the networks entry, as the metrics files are
    labels = {Path(p).stem: run_of(d)["method_label"] for p, d in zip(metrics, docs)}
    written += _frame_figures(out_dir, frames, labels, default_setting, spec, dataset)
    sections.append("Figures: " + ", ".join(f"[{p.name}]({p.name})" for p in written if p.suffix == ".png") + "\n")
    from pcss.io.atomic import atomic_path

    index = out_dir / "index.md"
    with atomic_path(index) as tmp:
        tmp.write_text("\n".join(sections))
    return [*written, index]


def _history_figure(out_dir: Path, histories, dataset) -> list[Path]:
    loaded = []
    for path in histories:
        hist = json.loads(Path(path).read_text())
        stem = Path(path).name.removesuffix(".history.json")
        loaded.append((f"{stem} {Path(path).parent.name}", hist))
    if not loaded:
        return []
    return write_figure(history_figure(loaded, f"Training histories, {dataset}"), out_dir / "training_history")


def _frame_figures(out_dir: Path, frames, labels, default_setting, spec, dataset) -> list[Path]:
    order = {net: i for i, net in enumerate(FIGURE_ORDER)}
    per_network = sorted(((Path(p).stem, _read_frames(p)) for p in frames),
                         key=lambda item: order.get(item[0], len(order)))
    if not per_network or not per_network[0][1]:
        return []
    with np.load(frames[0], allow_pickle=False) as z:
        names = [str(n) for n in z["class_names"]]
    written: list[Path] = []
    strip_fig, points_fig = spec["figures"]
    for key, first in per_network[0][1].items():
        preds_img = [(labels.get(net, net), f[key]["pred_image"]) for net, f in per_network if key in f]
        preds_pts = [(labels.get(net, net), f[key]["pred"]) for net, f in per_network if key in f]
        fig = strips_figure(first["truth_image"], preds_img, names, first["range_image"],
                            f"Figure {strip_fig}: range images, {dataset} test {key} ({default_setting})")
        written += write_figure(fig, out_dir / f"figure_{strip_fig.replace('.', '_')}_{key}")
        fig = points_figure(first["xyz"], first["truth"], preds_pts, names,
                            f"Figure {points_fig}: points by class, {dataset} test {key}")
        written += write_figure(fig, out_dir / f"figure_{points_fig.replace('.', '_')}_{key}")
    return written
