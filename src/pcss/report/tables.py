"""Chapter 2's tables regenerated in the thesis's layouts, the published numbers beside them.

- Tables 2.3-2.6: overall accuracy (%), rows = support, columns = classifier; one table per
  test area (2.3 Dublin City Area 1, 2.4 Dublin City Area 2, 2.5 Vaihingen, 2.6 Oakland3D).
- Tables 2.7 (Vaihingen) and 2.8 (Oakland3D): per-class F1, average F1 and OA (%); the
  thesis's rows are kept as published and this run's best-OA run is added, with its
  difference from the thesis's own "This study" row.
- Table 2.9: train and test seconds per classifier (rows Train_<dataset>, Test_<area>).

Every regenerated value ``run`` stands beside the thesis's value ``thesis`` and ``diff`` =
run - thesis. Inputs are metrics documents (``pcss.results.metrics``; rows are their run's
``variant_label``, columns their ``method`` with its ``method_label``, areas their ``split``),
and the reference CSVs shipped in ``pcss/data/reference/``.

Which run goes into which thesis table is a list of *sections* (config ``report:
thesis_tables``; ``DEFAULT_SECTIONS`` otherwise): ``{dataset, test_area, table, demo}``. A demo
section (synthetic test_area1 <-> Table 2.3, Autzen <-> Table 2.6, ...) gets the same layout
with its own dataset in the title, so the demo exercises exactly the code the thesis run uses.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from pcss.errors import ConfigError
from pcss.results.run import run_of
from pcss.schema import builtin

REFERENCE_DIR = builtin("reference")
PARTS = ("run", "thesis", "diff")


@dataclass(frozen=True)
class ThesisTable:
    """One thesis table: its id, kind, reference CSV and the thesis's name for its area."""

    id: str
    kind: str            # "oa", "f1" or "times"
    file: str
    title: str
    train_row: str = ""  # Table 2.9 rows of this area (OA tables only)
    test_row: str = ""
    f1_table: str = ""   # the F1 comparison table of this area, if the thesis has one


TABLES: dict[str, ThesisTable] = {t.id: t for t in (
    ThesisTable("2.3", "oa", "table_2_3.csv", "Overall accuracy (%), Dublin City Area 1",
                "dublin", "dublinA1"),
    ThesisTable("2.4", "oa", "table_2_4.csv", "Overall accuracy (%), Dublin City Area 2",
                "dublin", "dublinA2"),
    ThesisTable("2.5", "oa", "table_2_5.csv", "Overall accuracy (%), Vaihingen",
                "vaihingen", "vaihingen", "2.7"),
    ThesisTable("2.6", "oa", "table_2_6.csv", "Overall accuracy (%), Oakland3D",
                "oakland", "oakland", "2.8"),
    ThesisTable("2.7", "f1", "table_2_7.csv", "F1 (%) compared with previous studies, Vaihingen"),
    ThesisTable("2.8", "f1", "table_2_8.csv", "F1 (%) compared with previous studies, Oakland3D"),
    ThesisTable("2.9", "times", "table_2_9.csv", "Training and testing duration (s)"),
)}

DEFAULT_SECTIONS: tuple[dict[str, Any], ...] = (
    {"dataset": "dublin_city", "test_area": "test_area1", "table": "2.3"},
    {"dataset": "dublin_city", "test_area": "test_area2", "table": "2.4"},
    {"dataset": "vaihingen", "test_area": "test", "table": "2.5"},
    {"dataset": "oakland", "test_area": "test", "table": "2.6"},
    {"dataset": "synthetic_als", "test_area": "test_area1", "table": "2.3", "demo": True},
    {"dataset": "synthetic_als", "test_area": "test_area2", "table": "2.4", "demo": True},
    {"dataset": "autzen", "test_area": "test", "table": "2.6", "demo": True},
)

# Column heads as printed: SGD in Tables 2.3-2.6, SVM in Table 2.9 (same classifier).
THESIS_COLUMNS = {"LDA": "lda", "RF": "rf", "GNB": "gnb", "LR": "lr", "MLP": "mlp", "DT": "dt",
                  "SGD": "svm", "SVM": "svm", "KNN": "knn"}


# --------------------------------------------------------------------------- inputs

def load_reference(table: str, reference_dir: str | Path = REFERENCE_DIR) -> pd.DataFrame:
    """A thesis table's published values (``#`` lines are the citation header)."""
    spec = _table(table)
    path = Path(reference_dir) / spec.file
    if not path.is_file():
        raise FileNotFoundError(f"reference table {spec.id} not found at {path}")
    df = pd.read_csv(path, comment="#", dtype={"support": str, "method": str,
                                                "phase": str, "area": str})
    key = {"oa": ["support"], "f1": ["method"], "times": ["phase", "area"]}[spec.kind]
    return df.set_index(key)


def _table(table: str) -> ThesisTable:
    key = str(table).removeprefix("Table ").removeprefix("table_").replace("_", ".")
    if key not in TABLES:
        raise ConfigError(f"unknown thesis table {table!r}; known: {sorted(TABLES)}")
    return TABLES[key]


def _run(m: Mapping[str, Any]) -> dict[str, Any]:
    return run_of(m, "metrics document")


def support_key(label: str) -> tuple:
    """Sort key of support labels: R0.5 < R1 < R1.5 ..., then any other label by name."""
    try:
        return (0, float(label[1:]))
    except ValueError:
        return (1, label)


# The thesis's column order (Tables 2.3-2.6): LDA RF GNB LR MLP DT SGD KNN, by method id.
THESIS_ORDER = tuple(dict.fromkeys(THESIS_COLUMNS.values()))


def method_key(method: str) -> tuple:
    """Sort key of method ids: the thesis's order, then any other method by name."""
    return (THESIS_ORDER.index(method), "") if method in THESIS_ORDER else (len(THESIS_ORDER), method)


def _labels(metrics: Iterable[Mapping[str, Any]], table_kind: str = "oa") -> dict[str, str]:
    """method id -> its column head: the documents' method_label (Table 2.9 prints the SGD
    classifier as SVM)."""
    out = {}
    for m in metrics:
        run = _run(m)
        out[run["method"]] = "SVM" if (run["method"] == "svm" and table_kind == "times") \
            else run["method_label"]
    return out


def select(metrics: Iterable[Mapping[str, Any]], dataset: str,
           test_area: str | None = None, setting: str | None = None) -> list[Mapping[str, Any]]:
    """The metrics of one dataset (and test split, when given) in one setting (None: the
    experiment's default, not its comparison variants)."""
    out = []
    for m in metrics:
        run = _run(m)
        if (run["dataset"] == dataset and (test_area is None or run.get("split") == test_area)
                and run.get("setting") == setting):
            out.append(m)
    return out


def settings_table(metrics: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """OA (%) of one test area per (setting, classifier) and support: the default setting and
    its comparison variants side by side (cells a variant did not run are NaN)."""
    runs: dict[tuple[str, str], dict[str, float]] = {}
    order: dict[str, int] = {}
    for m in metrics:
        run = _run(m)
        label = run.get("setting_label") or "default"
        order.setdefault(label, 0 if run.get("setting") is None else len(order) + 1)
        runs.setdefault((label, run["method"]), {})[run["variant_label"]] = _pct(m.get("overall_accuracy"))
    labels = _labels(metrics)
    rows = sorted(runs, key=lambda k: (order[k[0]], method_key(k[1])))
    supports = sorted({s for cells in runs.values() for s in cells}, key=support_key)
    df = pd.DataFrame([[runs[r].get(s, np.nan) for s in supports] for r in rows],
                      index=pd.MultiIndex.from_tuples([(a, labels[b]) for a, b in rows],
                                                      names=["setting", "classifier"]),
                      columns=pd.Index(supports, name="support"))
    return df.astype(float).round(2)


def _pct(value: Any) -> float:
    return np.nan if value is None else 100.0 * float(value)


# --------------------------------------------------------------------------- Tables 2.3-2.6

def oa_table(metrics: Iterable[Mapping[str, Any]], table: str = "2.3",
             reference: pd.DataFrame | None = None) -> pd.DataFrame:
    """Support x classifier OA (%) of one test area, ``run | thesis | diff`` per classifier.

    ``metrics`` must already be one test area's (see ``select``); duplicates of a
    (scale, classifier) cell are an error. Rows are the union of the thesis's supports and
    this run's, in radius order; columns the thesis's eight, then any other classifier run.
    """
    spec = _table(table)
    ref = load_reference(spec.id) if reference is None else reference
    metrics = list(metrics)
    labels = _labels(metrics)
    runs: dict[tuple[str, str], float] = {}
    for m in metrics:
        run = _run(m)
        cell = (run["variant_label"], run["method"])
        if cell in runs:
            raise ValueError(f"two metrics documents for support {cell[0]}, classifier {cell[1]} "
                             f"of dataset {run['dataset']!r}, test area {run.get('split')!r}")
        runs[cell] = _pct(m.get("overall_accuracy"))
    ref_cols = {THESIS_COLUMNS.get(c, c.lower()): c for c in ref.columns}
    classifiers = list(dict.fromkeys([*ref_cols, *(c for _, c in sorted(runs))]))
    supports = sorted(set(ref.index) | {s for s, _ in runs}, key=support_key)
    data = {}
    for clf in classifiers:
        label = labels.get(clf) or ref_cols.get(clf) or clf.upper()
        thesis = [ref.at[s, ref_cols[clf]] if clf in ref_cols and s in ref.index else np.nan
                  for s in supports]
        mine = [runs.get((s, clf), np.nan) for s in supports]
        data[(label, "run")] = mine
        data[(label, "thesis")] = thesis
        data[(label, "diff")] = np.subtract(mine, np.asarray(thesis, float))
    df = pd.DataFrame(data, index=pd.Index(supports, name="support"))
    df.columns = pd.MultiIndex.from_tuples(df.columns, names=["classifier", "value"])
    return df.astype(float).round(2)


# --------------------------------------------------------------------------- Tables 2.7, 2.8

def best_run(metrics: Iterable[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The run with the highest OA (ties: the first), as the thesis reports its best."""
    best = None
    for m in metrics:
        oa = m.get("overall_accuracy")
        if oa is not None and (best is None or oa > best.get("overall_accuracy")):
            best = m
    return best


def f1_table(metrics: Iterable[Mapping[str, Any]], table: str = "2.7",
             reference: pd.DataFrame | None = None, label: str | None = None) -> pd.DataFrame:
    """The thesis's comparison rows as published, then this run's best-OA run (F1 per class,
    average F1 = mean of the class F1s, OA; %), then its difference from "This study"."""
    spec = _table(table)
    ref = load_reference(spec.id) if reference is None else reference
    best = best_run(list(metrics))
    df = ref.astype(float).copy()
    if best is None:
        return df.round(2)
    run = _run(best)
    classes = list(best.get("class_names") or [])
    f1 = {c: _pct((best.get("per_class") or {}).get(c, {}).get("f1")) for c in classes}
    row = {**f1, "average_f1": float(np.nanmean(list(f1.values()))) if f1 else np.nan,
           "overall_accuracy": _pct(best.get("overall_accuracy"))}
    name = label or f"This run ({run['method_label']}, {run['variant_label']})"
    missing = [c for c in row if c not in df.columns]   # a demo's own classes: before the means
    df = df.reindex(columns=[*(c for c in df.columns if c not in ("average_f1", "overall_accuracy")),
                             *missing, "average_f1", "overall_accuracy"])
    df.loc[name] = pd.Series(row)
    if "This study" in ref.index:
        df.loc["diff (this run - This study)"] = df.loc[name] - df.loc["This study"]
    df.index.name = "method"
    return df.round(2)


# --------------------------------------------------------------------------- Table 2.9

def times_table(metrics: Iterable[Mapping[str, Any]], sections: Sequence[Mapping[str, Any]] | None = None,
                reference: pd.DataFrame | None = None) -> pd.DataFrame:
    """Train and test seconds, ``run | thesis | diff`` per classifier.

    Rows (phase, area, thesis row): ``("train", "dublin", "dublin")``, ``("test",
    "synthetic_als/test_area1", "dublinA1")``: a thesis section's rows carry the thesis's names,
    a demo section's its own dataset and area, beside the thesis row it stands for. Only rows
    with a run appear. A run's value is the median over the supports (and, for training, the
    test areas) it was timed at: the thesis gives one number and does not say which support.
    """
    ref = load_reference("2.9") if reference is None else reference
    sections = list(DEFAULT_SECTIONS if sections is None else sections)
    metrics = list(metrics)
    labels = _labels(metrics, "times")
    cells: dict[tuple[str, str, str], dict[str, list[float]]] = {}
    for m in metrics:
        run = _run(m)
        sec = section_for(run, sections)
        if sec is None:
            continue
        clf = run["method"]
        for row, key in zip(_time_rows(_table(sec["table"]), sec, run), ("train_seconds", "test_seconds")):
            if m.get(key) is not None:
                cells.setdefault(row, {}).setdefault(clf, []).append(float(m[key]))
    rows = sorted(cells, key=lambda r: r[0] != "train")   # stable: train rows first, as printed
    ref_cols = {THESIS_COLUMNS.get(c, c.lower()): c for c in ref.columns}
    classifiers = list(dict.fromkeys([*ref_cols, *sorted(c for r in cells.values() for c in r)]))
    data = {}
    for clf in classifiers:
        mine = [statistics.median(cells[r][clf]) if clf in cells[r] else np.nan for r in rows]
        thesis = [ref.at[(p, t), ref_cols[clf]] if clf in ref_cols and (p, t) in ref.index
                  else np.nan for p, _, t in rows]
        label = labels.get(clf) or ref_cols.get(clf) or clf.upper()
        data[(label, "run")] = mine
        data[(label, "thesis")] = thesis
        data[(label, "diff")] = np.subtract(mine, np.asarray(thesis, float))
    index = pd.MultiIndex.from_tuples(rows, names=["phase", "area", "thesis_row"]) if rows else \
        pd.MultiIndex.from_arrays([[], [], []], names=["phase", "area", "thesis_row"])
    df = pd.DataFrame(data, index=index)
    df.columns = pd.MultiIndex.from_tuples(df.columns, names=["classifier", "value"])
    return df.astype(float).round(2)


def _time_rows(spec: ThesisTable, section: Mapping[str, Any], run: Mapping[str, Any]):
    """(phase, area, thesis row) for training and testing: thesis names for a thesis section,
    the run's own dataset / area for a demo one."""
    if not section.get("demo"):
        return ("train", spec.train_row, spec.train_row), ("test", spec.test_row, spec.test_row)
    area = run.get("split") or "test"
    return (("train", run["dataset"], spec.train_row),
            ("test", f"{run['dataset']}/{area}", spec.test_row))


# --------------------------------------------------------------------------- sections

def section_for(run: Mapping[str, Any], sections: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The first section matching the run's dataset and test split (a section without
    test_area matches any split)."""
    for sec in sections:
        if sec.get("dataset") == run.get("dataset") and \
                sec.get("test_area") in (None, run.get("split")):
            return sec
    return None


def check_sections(sections: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Validate config sections; ConfigError naming the bad entry."""
    out = []
    for i, sec in enumerate(sections):
        unknown = sorted(set(sec) - {"dataset", "test_area", "table", "demo"})
        if unknown or "dataset" not in sec or "table" not in sec:
            raise ConfigError(f"report/thesis_tables[{i}]: needs dataset and table, allows "
                              f"test_area and demo; got {dict(sec)}")
        if _table(sec["table"]).kind != "oa":
            raise ConfigError(f"report/thesis_tables[{i}]: table {sec['table']} is not an OA "
                              "table (2.3-2.6); its F1 and time tables follow from it")
        out.append(dict(sec))
    return out


def _section_title(spec: ThesisTable, sec: Mapping[str, Any], area: str | None) -> str:
    where = sec["dataset"] + (f" {area}" if area else "")
    if sec.get("demo"):
        return f"Table {spec.id} layout, demo variant: {where} (thesis values: {spec.title})"
    return f"Table {spec.id}: {spec.title} ({where})"


def report_tables(metrics: Iterable[Mapping[str, Any]],
                  sections: Sequence[Mapping[str, Any]] | None = None,
                  reference_dir: str | Path = REFERENCE_DIR) -> dict[str, tuple[str, pd.DataFrame]]:
    """Every table the metrics allow: ``{stem: (title, DataFrame)}``.

    Stems: ``table_2_3_<dataset>_<area>`` (OA), ``table_2_7_<dataset>_<area>`` (F1; for
    sections whose thesis table has no F1 comparison, ``f1_<dataset>_<area>`` with no
    reference rows), ``table_2_9`` (times).
    """
    metrics = list(metrics)
    sections = check_sections(DEFAULT_SECTIONS if sections is None else sections)
    groups: dict[tuple[str, str | None], list] = {}
    for m in metrics:
        run = _run(m)
        if section_for(run, sections) is not None:
            groups.setdefault((run["dataset"], run.get("split")), []).append(m)
    out = {}
    for (dataset, area), group in groups.items():
        sec = section_for({"dataset": dataset, "split": area}, sections)
        spec = _table(sec["table"])
        tag = f"{dataset}_{area}" if area else dataset
        ref = load_reference(spec.id, reference_dir)
        out[f"table_{spec.id.replace('.', '_')}_{tag}"] = (_section_title(spec, sec, area),
                                                          oa_table(group, spec.id, ref))
        out.update(_f1_entry(group, spec, sec, area, tag, reference_dir))
    if groups:
        out["table_2_9"] = (f"Table 2.9: {TABLES['2.9'].title}",
                            times_table(metrics, sections, load_reference("2.9", reference_dir)))
    return out


def _f1_entry(group, spec: ThesisTable, sec, area, tag, reference_dir):
    if spec.f1_table:
        f1_spec = _table(spec.f1_table)
        ref = load_reference(f1_spec.id, reference_dir)
        stem = f"table_{f1_spec.id.replace('.', '_')}_{tag}"
        return {stem: (_section_title(f1_spec, sec, area), f1_table(group, f1_spec.id, ref))}
    empty = pd.DataFrame(columns=["average_f1", "overall_accuracy"],
                         index=pd.Index([], name="method"), dtype=float)
    title = f"F1 (%) of the best run, {sec['dataset']}" + (f" {area}" if area else "")
    return {f"f1_{tag}": (title, f1_table(group, "2.7", empty))}


# --------------------------------------------------------------------------- output

def _flat(df: pd.DataFrame) -> pd.DataFrame:
    """One header row: ``RF run``, ``RF thesis``, ``RF diff``; index levels as columns."""
    flat = df.copy()
    if isinstance(flat.columns, pd.MultiIndex):
        flat.columns = [" ".join(str(p) for p in c) for c in flat.columns]
    return flat.reset_index()


def to_markdown(df: pd.DataFrame, title: str | None = None) -> str:
    flat = _flat(df)
    flat = flat.astype(object).where(flat.notna(), None)   # tabulate's missingval needs None
    body = flat.to_markdown(index=False, floatfmt=".2f", missingval="-")
    return (f"**{title}**\n\n" if title else "") + body + "\n"


def to_latex(df: pd.DataFrame, title: str | None = None) -> str:
    """A ``table`` environment; classifiers as multicolumn heads over run / thesis / diff."""
    return df.to_latex(float_format="%.2f", na_rep="--", escape=True, multicolumn=True,
                       multicolumn_format="c", caption=_latex_escape(title) if title else None,
                       position="htbp")


def _latex_escape(text: str) -> str:
    for char in "&%$#_{}":
        text = text.replace(char, "\\" + char)
    return text


def write_table(df: pd.DataFrame, stem: str | Path, title: str | None = None,
                formats: Sequence[str] = ("csv", "md", "tex")) -> list[Path]:
    """Write ``stem.csv`` / ``.md`` / ``.tex`` atomically; returns the files written."""
    from pcss.io.atomic import atomic_path

    render = {"csv": lambda: _flat(df).to_csv(index=False, float_format="%.2f"),
              "md": lambda: to_markdown(df, title), "tex": lambda: to_latex(df, title)}
    written = []
    for fmt in formats:
        if fmt not in render:
            raise ValueError(f"unknown table format {fmt!r}; known: {sorted(render)}")
        target = Path(f"{stem}.{fmt}")
        text = render[fmt]()
        with atomic_path(target) as tmp:
            tmp.write_text(text)
        written.append(target)
    return written


def write_report_tables(metrics: Iterable[Mapping[str, Any]], out_dir: str | Path,
                        sections: Sequence[Mapping[str, Any]] | None = None,
                        reference_dir: str | Path = REFERENCE_DIR,
                        formats: Sequence[str] = ("csv", "md", "tex")) -> list[Path]:
    """``report_tables`` written under ``out_dir``; returns the files."""
    written = []
    for stem, (title, df) in report_tables(metrics, sections, reference_dir).items():
        written += write_table(df, Path(out_dir) / stem, title, formats)
    return written
