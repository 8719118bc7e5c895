"""Chapter 4's tables and figures: the reference Tables 4.1-4.6 against the thesis text, class
tables from metrics documents (run beside published, "not run" where no document), SPG's
published-only table, and the whole report with its index."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from pcss.report.chapter4 import (LAYOUTS, NOT_RUN, class_table, display_table, layout_for, load_reference,
                                  not_run, qualitative_figure, subset_panels, write_chapter4)
from pcss.results.metrics import metrics_json, read_metrics
from pcss.results.run import run_keys

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "src" / "pcss" / "data" / "reference"
TABLE_DATASETS = {"4.1": "toronto3d", "4.2": "toronto3d", "4.3": "sztaki_citymls", "4.4": "sztaki_citymls",
                  "4.5": "paris_carla3d", "4.6": "paris_carla3d"}
SUBSETS = {"toronto3d": [f"T{i}" for i in range(1, 11)], "sztaki_citymls": [f"S{i}" for i in range(1, 6)],
           "paris_carla3d": [f"P{i}" for i in range(1, 11)]}
TORONTO = ["road", "road_marking", "natural", "building", "utility_line", "pole", "car", "fence"]

SPOT = {   # (table, subset, column): value as printed, most of them quoted in the prose of 4.5
    ("4.1", "T1", "fence"): 7.95,              # printed with two decimals
    ("4.1", "T1", "mIoU"): 60.8,               # "for T_1 are 60.8% and 74.2%"
    ("4.1", "T1", "M.A."): 74.2,
    ("4.1", "T5", "building"): 92.2,           # "Buildings ... 92.2%"
    ("4.1", "T5", "fence"): 31.9,              # "Fence ... T_5 subset as 31.9%"
    ("4.1", "T9", "M.A."): 87.4,               # "87.4% using the T_9 subset"
    ("4.1", "T10", "M.A."): 87.2,
    ("4.2", "T9", "M.A."): 75.9,               # "75.9% M.A. and 69.8% mIoU"
    ("4.2", "T9", "mIoU"): 69.8,
    ("4.2", "T8", "mIoU"): 67.5,
    ("4.2", "T3", "road_marking"): 0.0,
    ("4.3", "S3", "mIoU"): 84.1,               # "84.1% and 93.7%"
    ("4.3", "S3", "M.A."): 93.7,
    ("4.3", "S3", "car"): 73.0,
    ("4.3", "S4", "tram_bus"): 89.8,
    ("4.4", "S3", "phantom"): 68.0,            # "Phantom ... S_3 subset with 68.0%"
    ("4.4", "S5", "street_furniture"): 50.1,   # "50.1% IoU for street furniture"
    ("4.4", "S3", "mIoU"): 79.5,               # the text says 84.1: the table is the reference
    ("4.5", "P1", "mIoU"): 42.7,               # "The lowest mIoU with 42.7%"
    ("4.5", "P8", "mIoU"): 55.2,               # "P_8 and P_{10} have 55.2% mIoU"
    ("4.5", "P7", "road_line"): 72.3,
    ("4.5", "P10", "terrain"): 5.0,              # the Discussion says 55.8 (Table 4.6's)
    ("4.6", "P5", "vehicles"): 87.0,           # "87.0% and 91.6% ... P_5 and P_9"
    ("4.6", "P9", "vehicles"): 91.6,
    ("4.6", "P8", "terrain"): 55.8,            # "Terrain class reached 55.8% IoU in P_8 and P_10"
    ("4.6", "P3", "mIoU"): 52.3,               # "The lowest IoU (52.3%) ... P_3"
    ("4.6", "P10", "mIoU"): 59.0,
}


@pytest.mark.parametrize("table,row,column", list(SPOT))
def test_spot_checked_cell(table, row, column):
    assert load_reference(table).at[row, column] == pytest.approx(SPOT[(table, row, column)], abs=1e-9)


def _registry_names(dataset: str) -> list[str]:
    entry = yaml.safe_load((REPO / "src" / "pcss" / "data" / "datasets" / f"{dataset}.yaml").read_text())
    return entry["class_maps"][entry["default_class_map"]]["names"]


@pytest.mark.parametrize("tid", sorted(TABLE_DATASETS))
def test_each_table_has_the_registry_classes_the_subsets_and_its_citation(tid):
    df = load_reference(tid)
    dataset = TABLE_DATASETS[tid]
    assert list(df.columns) == [*_registry_names(dataset), "mIoU", "M.A."]
    assert list(df.index) == SUBSETS[dataset]
    assert not df.isna().any().any()
    head = (REFERENCE / f"table_{tid.replace('.', '_')}.csv").read_text().splitlines()
    assert head[0].startswith(f"# Thesis Table {tid}:") and head[1].startswith("# Source:")


# --------------------------------------------------------------------------- against the thesis text

def _thesis_text() -> str:
    data = Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data"))
    path = data.resolve().parent / "thesis" / "atik-thesis-pcss.txt"
    if not path.is_file():
        pytest.skip(f"thesis text not found at {path}")
    return path.read_text(encoding="utf-8")


def _printed(text: str, tid: str) -> tuple[list[str], list[str], np.ndarray]:
    """(row labels, column heads, values) of the tab-separated table after 'Table <tid> : '."""
    lines = text.splitlines()
    i = next(i for i, line in enumerate(lines) if line.startswith(f"Table {tid} :"))
    while "\t" not in lines[i]:
        i += 1
    header = lines[i].split("\t")[1:]
    rows, values = [], []
    for line in lines[i + 1:]:
        if "\t" not in line:
            break
        cells = line.split("\t")
        rows.append(cells[0])
        values.append([float(c) for c in cells[1:]])
    return rows, header, np.asarray(values)


def _subset(label: str) -> str:
    return re.sub(r"[_{}\s]", "", label)         # 'T_{10}' -> 'T10'


def _column(head: str) -> str:
    head = {"Road mrk.": "road_marking", "Util. line": "utility_line", "Tram/Bus": "tram_bus",
            "Street Fr.": "street_furniture", "Street Furn.": "street_furniture"}.get(head, head)
    return head if head in ("mIoU", "M.A.") else head.lower().replace(" ", "_")


@pytest.mark.parametrize("tid", sorted(TABLE_DATASETS))
def test_every_cell_matches_the_thesis_text(tid):
    rows, header, values = _printed(_thesis_text(), tid)
    if header[0].startswith("P_"):               # Tables 4.5 / 4.6: printed transposed
        rows, header, values = header, rows, values.T
    df = load_reference(tid)
    assert list(df.index) == [_subset(r) for r in rows]
    assert list(df.columns) == [_column(h) for h in header]
    np.testing.assert_array_equal(df.to_numpy(float), values, err_msg=tid)


def test_layout_figure_numbers_match_the_captions():
    text = _thesis_text()
    words = {"toronto3d": "Toronto3D", "sztaki_citymls": "SZTAKI-CityMLS", "paris_carla3d": "Paris"}
    for layout, spec in LAYOUTS.items():
        for network, (table, figure) in spec["networks"].items():
            net = {"randlanet": "RandLA-Net", "spg": "SPG"}[network]
            assert re.search(rf"^Table {table} : Class-based results of {net} on subsets of {words[layout]}\.",
                             text, re.M), (layout, network, table)
            assert re.search(rf"^Figure {figure} : Qualitative results of the methods for {words[layout]}"
                             rf"( dataset)? with {net}\.", text, re.M), (layout, network, figure)


# --------------------------------------------------------------------------- tables from documents

def _doc(tmp_path, network, subset, diag, names=TORONTO, dataset="toronto3d", label="RandLA-Net"):
    cm = np.diag(diag).astype(np.int64)
    cm[0, 1] = 10                                   # some road taken for road marking
    path = tmp_path / f"{network}-{subset}.metrics.json"
    metrics_json(path, cm, names, run=run_keys("points", network, subset, dataset, "test",
                                               method_label=label, variant_label=subset))
    return path


@pytest.fixture
def two_runs(tmp_path):
    return [_doc(tmp_path, "randlanet", "T1", [90, 40, 80, 70, 60, 50, 40, 0]),
            _doc(tmp_path, "randlanet", "T3", [90, 40, 80, 70, 60, 50, 40, 30])]


def test_class_table_puts_the_run_beside_the_published_values(two_runs):
    docs = [read_metrics(p) for p in two_runs]
    df = class_table(docs, "randlanet", "4.1")
    assert list(df.index) == SUBSETS["toronto3d"]
    assert list(df.columns.get_level_values(0).unique()) == [*TORONTO, "mIoU", "M.A.", "OA"]
    t1 = docs[0]
    assert df.at["T1", ("road", "run")] == pytest.approx(round(100 * 90 / 100, 1))
    assert df.at["T1", ("road_marking", "run")] == pytest.approx(round(100 * 40 / 50, 1))
    assert df.at["T1", ("mIoU", "run")] == pytest.approx(round(100 * t1["mean_iou"], 1))
    assert df.at["T1", ("M.A.", "run")] == pytest.approx(round(100 * t1["mean_accuracy"], 1))
    assert df.at["T1", ("OA", "run")] == pytest.approx(round(100 * t1["overall_accuracy"], 1))
    assert math.isnan(df.at["T1", ("fence", "run")])         # absent from truth and prediction
    assert df.at["T3", ("fence", "run")] == 100.0
    assert df.at["T1", ("fence", "thesis")] == 7.95          # as printed
    assert df.at["T1", ("mIoU", "thesis")] == 60.8
    assert df.at["T2", ("road", "run")] == NOT_RUN and df.at["T2", ("OA", "run")] == NOT_RUN
    assert df.at["T2", ("road", "thesis")] == 94.0
    assert not_run(df) == [s for s in SUBSETS["toronto3d"] if s not in ("T1", "T3")]


def test_spg_table_is_the_published_one_with_not_run(two_runs):
    docs = [read_metrics(p) for p in two_runs]
    df = class_table(docs, "spg", "4.2")
    assert not_run(df) == SUBSETS["toronto3d"]
    run_cells = df.xs("run", axis=1, level="value")
    assert (run_cells == NOT_RUN).all().all()
    assert df.at["T9", ("fence", "thesis")] == 37.3 and df.at["T1", ("M.A.", "thesis")] == 68.8


def test_an_spg_document_fills_the_spg_table(tmp_path):
    doc = read_metrics(_doc(tmp_path, "spg", "T9", [5, 5, 5, 5, 5, 5, 5, 5], label="SPG"))
    df = class_table([doc], "spg", "4.2")
    assert df.at["T9", ("road", "run")] == pytest.approx(round(100 * 5 / 15, 1))
    assert df.at["T9", ("road", "thesis")] == 94.4
    assert "T9" not in not_run(df)


def test_a_superpoint_networks_table_prints_its_partitions_oracle_oa(tmp_path):
    path = _doc(tmp_path, "spg", "T9", [5, 5, 5, 5, 5, 5, 5, 5], label="SPG")
    doc = {**read_metrics(path), "test_pass": {"oracle_oa": 0.9876}}
    df = class_table([doc], "spg", "4.2")
    assert df.at["T9", ("oracle OA", "run")] == 98.8 and df.at["T1", ("oracle OA", "run")] == NOT_RUN
    assert ("oracle OA", "run") not in class_table([read_metrics(path)], "spg", "4.2").columns


def test_demo_classes_and_subsets_outside_the_thesis(tmp_path):
    names = [*TORONTO, "sidewalk", "curb"]
    docs = [read_metrics(_doc(tmp_path, "randlanet", s, [9] * 10, names, "synthetic_mls"))
            for s in ("T1", "selected", "D11", "D2")]
    df = class_table(docs, "randlanet", "4.1")
    assert list(df.index) == [*SUBSETS["toronto3d"], "D2", "D11", "selected"]
    assert math.isnan(df.at["T1", ("sidewalk", "thesis")])   # no published class of that name
    assert math.isnan(df.at["D2", ("road", "thesis")])
    assert df.at["D11", ("curb", "run")] == 100.0
    assert df.at["T1", ("car", "thesis")] == 76.9


def test_duplicate_documents_are_refused(two_runs):
    doc = read_metrics(two_runs[0])
    with pytest.raises(ValueError, match="two metrics documents"):
        class_table([doc, doc], "randlanet", "4.1")


def test_display_keeps_printed_digits_and_not_run(two_runs):
    shown = display_table(class_table([read_metrics(p) for p in two_runs], "randlanet", "4.1"))
    assert shown.at["T1", ("fence", "thesis")] == "7.95"
    assert shown.at["T1", ("road", "thesis")] == "69.40"
    assert shown.at["T2", ("road", "run")] == NOT_RUN


# --------------------------------------------------------------------------- figures and the report

def _render(path, n, names=TORONTO, seed=0, unlabelled=True):
    rng = np.random.default_rng(seed)
    truth = rng.integers(0, len(names), n)
    pred = truth.copy()
    pred[: n // 4] = rng.integers(0, len(names), n // 4)
    if unlabelled:
        truth[::7] = -1
        pred[::11] = -1
    np.savez(path, xyz=rng.uniform(0, 50, (n, 3)).astype(np.float32), truth=truth.astype(np.int64),
             pred=pred.astype(np.int64), class_names=np.array(names))
    return path


def test_panels_with_unlabelled_points_draw(tmp_path):
    from pcss.report.chapter4 import read_render

    renders = [(s, read_render(_render(tmp_path / f"{s}.npz", 300, seed=i))) for i, s in enumerate(("T1", "T3"))]
    panels, names = subset_panels(renders)
    assert [p[0] for p in panels] == ["(a) ground truth", "(b) T1", "(c) T3"]
    assert (panels[0][2] == -1).any()
    fig = qualitative_figure(panels, names, title="test")
    fig.canvas.draw()


def test_write_chapter4_writes_tables_figures_and_an_index(tmp_path, two_runs):
    out = tmp_path / "report"
    renders = [_render(tmp_path / f"r{i}.npz", 400, seed=i) for i in range(len(two_runs))]
    written = write_chapter4(out, metrics=two_runs, renders=renders, layout=None, dataset="synthetic_mls")
    names = [p.name for p in written]
    for stem in ("table_4_1", "table_4_2"):
        assert {f"{stem}.csv", f"{stem}.md", f"{stem}.tex"} <= set(names)
    assert {"figure_4_5.png", "figure_4_5.svg"} <= set(names)
    assert not any(n.startswith("figure_4_6") for n in names)        # SPG: nothing to draw
    assert names[-1] == "index.md" and all(p.is_file() for p in written)
    index = (out / "index.md").read_text()
    for p in written[:-1]:
        assert f"({p.name})" in index
    assert "SPG: not run" in index and "Table 4.2" in index
    csv = (out / "table_4_1.csv").read_text()
    assert "not run" in csv and "7.95" in csv


def test_write_chapter4_layouts_and_pairing(tmp_path, two_runs):
    assert layout_for("paris_carla3d") == "paris_carla3d" and layout_for("synthetic_mls") == "toronto3d"
    with pytest.raises(ValueError, match="renders"):
        write_chapter4(tmp_path, metrics=two_runs, renders=[two_runs[0]], dataset="toronto3d")
    with pytest.raises(ValueError, match="layout"):
        write_chapter4(tmp_path, metrics=two_runs, layout="semanticposs", dataset="toronto3d")
    written = write_chapter4(tmp_path / "x", metrics=[], dataset="paris_carla3d")
    assert [p.name for p in written if p.suffix == ".csv"] == ["table_4_5.csv", "table_4_6.csv"]
