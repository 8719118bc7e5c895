"""Chapter 2 tables: this run's values beside the thesis's, in CSV / Markdown / LaTeX."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pcss.classic.jobs import classic_run
from pcss.errors import ConfigError
from pcss.report import tables as T
from pcss.results.metrics import metrics_dict

NAMES = ["building", "vegetation", "ground"]


def _oa_metrics(oa: float, dataset="synthetic_als", test_area="test_area1", scale="r3",
                classifier="rf", train_s=2.0, test_s=0.5):
    k = round(oa * 10_000)
    cm = [[k, 10_000 - k, 0], [0, 0, 0], [0, 0, 0]]              # OA = k / 10,000 exactly
    return metrics_dict(cm, NAMES, train_seconds=train_s, test_seconds=test_s,
                        run=classic_run(classifier, scale, dataset, test_area))


def test_oa_table_puts_the_thesis_value_and_difference_beside_each_run_value():
    ms = [_oa_metrics(0.95, scale="r3", classifier="rf"),
          _oa_metrics(0.80, scale="r0.5", classifier="sgd"),
          _oa_metrics(0.70, scale=1.5, classifier="knn")]
    df = T.oa_table(ms, "2.3")
    assert list(df.index) == ["R0.5", "R1", "R1.5", "R2", "R3"]
    assert df.loc["R3", ("RF", "run")] == 95.0
    assert df.loc["R3", ("RF", "thesis")] == 93.12
    assert df.loc["R3", ("RF", "diff")] == pytest.approx(1.88)
    assert df.loc["R0.5", ("SGD", "thesis")] == 83.27 and df.loc["R0.5", ("SGD", "run")] == 80.0
    assert df.loc["R1.5", ("KNN", "diff")] == pytest.approx(70.0 - 91.51)
    assert np.isnan(df.loc["R1", ("LDA", "run")]) and df.loc["R1", ("LDA", "thesis")] == 86.12
    assert [c for c, v in df.columns if v == "run"] == ["LDA", "RF", "GNB", "LR", "MLP", "DT", "SGD", "KNN"]


def test_oa_table_rejects_two_runs_for_one_cell_and_unknown_tables():
    with pytest.raises(ValueError, match="two metrics documents for support R3, classifier rf"):
        T.oa_table([_oa_metrics(0.9), _oa_metrics(0.8)], "2.3")
    with pytest.raises(ConfigError, match="unknown thesis table"):
        T.oa_table([], "2.10")


def test_f1_table_keeps_the_published_rows_and_adds_this_run():
    cm = np.array([[80, 10, 10], [5, 90, 5], [0, 0, 100]])        # OA 270 / 300
    best = metrics_dict(cm, NAMES, run=classic_run("svm", "r1.5", "vaihingen"))
    worse = _oa_metrics(0.5, dataset="vaihingen", test_area=None, scale="r1")
    df = T.f1_table([worse, best], "2.7")
    published = T.load_reference("2.7")
    pd.testing.assert_frame_equal(df.loc[published.index], published.astype(float))
    row = df.loc["This run (SGD, R1.5)"]
    f1 = [2 * 80 / (2 * 80 + 5 + 20), 2 * 90 / (2 * 90 + 10 + 10), 2 * 100 / (2 * 100 + 15)]
    assert row["building"] == pytest.approx(100 * f1[0], abs=0.005)
    assert row["average_f1"] == pytest.approx(100 * np.mean(f1), abs=0.005)
    assert row["overall_accuracy"] == 90.0
    diff = df.loc["diff (this run - This study)"]
    assert diff["overall_accuracy"] == pytest.approx(90.0 - 79.71)


def test_times_table_uses_thesis_rows_for_thesis_runs_and_own_rows_for_demos():
    ms = [_oa_metrics(0.9, dataset="dublin_city", test_area="test_area1", scale=s, classifier="mlp",
                      train_s=t, test_s=1.0) for s, t in (("r1", 10.0), ("r2", 30.0), ("r3", 20.0))]
    ms.append(_oa_metrics(0.9, test_area="test_area2", classifier="knn", train_s=0.5, test_s=4.0))
    df = T.times_table(ms)
    assert df.loc[("train", "dublin", "dublin"), ("MLP", "run")] == 20.0        # median of 10, 30, 20
    assert df.loc[("train", "dublin", "dublin"), ("MLP", "thesis")] == 635.98
    assert df.loc[("test", "dublinA1", "dublinA1"), ("MLP", "diff")] == pytest.approx(1.0 - 4.59)
    demo = df.loc[("test", "synthetic_als/test_area2", "dublinA2")]
    assert demo[("KNN", "run")] == 4.0 and demo[("KNN", "thesis")] == 833.53
    assert [r[0] for r in df.index] == ["train", "train", "test", "test"]


def test_report_tables_and_their_three_renderings(tmp_path):
    ms = [_oa_metrics(0.9 + 0.01 * i, test_area=a, scale=s, classifier=c)
          for i, (a, s, c) in enumerate([(a, s, c) for a in ("test_area1", "test_area2")
                                         for s in ("r1", "r3") for c in ("rf", "lda")])]
    ms.append(_oa_metrics(0.97, dataset="autzen", test_area="test", scale="r1.5", classifier="lda"))
    ms.append(_oa_metrics(0.5, dataset="not_mapped", test_area=None))  # no section: left out
    written = T.write_report_tables(ms, tmp_path)
    stems = sorted({p.stem for p in written})
    assert stems == ["f1_synthetic_als_test_area1", "f1_synthetic_als_test_area2",
                     "table_2_3_synthetic_als_test_area1", "table_2_4_synthetic_als_test_area2",
                     "table_2_6_autzen_test", "table_2_8_autzen_test", "table_2_9"]
    assert {p.suffix for p in written} == {".csv", ".md", ".tex"}
    csv = pd.read_csv(tmp_path / "table_2_6_autzen_test.csv")
    r15 = csv.set_index("support").loc["R1.5"]
    assert (r15["LDA run"], r15["LDA thesis"], r15["LDA diff"]) == (97.0, 96.34, 0.66)
    md = (tmp_path / "table_2_6_autzen_test.md").read_text()
    assert "demo variant: autzen" in md and "LDA run |" in md and "96.34" in md and "0.66" in md
    tex = (tmp_path / "table_2_6_autzen_test.tex").read_text()
    assert r"\multicolumn{3}{c}{LDA}" in tex and "96.34" in tex and r"\caption{" in tex
    assert r"Overall accuracy (\%)" in tex
    f1 = (tmp_path / "table_2_8_autzen_test.md").read_text()
    assert "Feng and Guo [85]" in f1 and "This run (LDA, R1.5)" in f1
    times = pd.read_csv(tmp_path / "table_2_9.csv")
    assert set(times["area"]) == {"synthetic_als", "synthetic_als/test_area1",
                                  "synthetic_als/test_area2", "autzen", "autzen/test"}


def test_sections_from_config_are_checked():
    assert T.check_sections([{"dataset": "x", "table": "2.4", "demo": True}])
    with pytest.raises(ConfigError, match=r"thesis_tables\[0\]"):
        T.check_sections([{"dataset": "x", "table": "2.4", "tabel": 1}])
    with pytest.raises(ConfigError, match="not an OA table"):
        T.check_sections([{"dataset": "x", "table": "2.9"}])


def test_settings_table_sets_each_variant_beside_the_default_and_select_keeps_them_apart():
    def doc(oa, clf, scale, setting=None, label=None):
        m = _oa_metrics(oa, test_area="test_area2", scale=scale, classifier=clf)
        if setting:
            m["run"].update(setting=setting, setting_label=label)
        return m

    ms = [doc(0.80, "rf", "r1"), doc(0.90, "lda", "r1"), doc(0.82, "rf", "r2"),
          doc(0.99, "rf", "r1", "above_ground", "height above ground")]
    df = T.settings_table(ms)
    assert list(df.index) == [("default", "LDA"), ("default", "RF"), ("height above ground", "RF")]
    assert df.loc[("height above ground", "RF"), "R1"] == 99.0
    assert np.isnan(df.loc[("height above ground", "RF"), "R2"])
    assert len(T.select(ms, "synthetic_als", "test_area2")) == 3
    assert len(T.select(ms, "synthetic_als", "test_area2", "above_ground")) == 1
