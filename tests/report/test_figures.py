"""The report's figures render headless and are written atomically as PNG and SVG; the
qualitative point-cloud figures (Chapters 2-4) read at page width: filled class regions, at
most 3 : 1, a colour per class name (issue 28)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib.colors import to_hex

from pcss.classic.jobs import classic_run
from pcss.report import chapter3, chapter4, clouds
from pcss.report import figures as F
from pcss.results.metrics import metrics_dict

NAMES = ["building", "vegetation", "ground"]


@pytest.fixture(scope="module")
def metrics():
    rng = np.random.default_rng(0)
    out = []
    for scale in ("r0.5", "r1", "r3"):
        for clf in ("lda", "rf", "knn"):
            cm = rng.integers(0, 50, (3, 3)) + np.diag([400, 300, 500])
            out.append(metrics_dict(cm, NAMES, run=classic_run(clf, scale, "d", "a")))
    return out


def _is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_prf_figure(metrics, tmp_path):
    fig = F.prf_figure(metrics, "Precision, recall and F1: demo")
    axes = fig.get_axes()
    assert len(axes) == 9                                   # 3 classes x 3 scores
    assert axes[0].get_title() == "building: Precision"
    assert len(axes[0].patches) == 9                        # 3 classifiers x 3 supports
    first = metrics[0]["per_class"]["building"]["precision"]   # LDA at R0.5, leftmost bar
    assert axes[0].patches[0].get_height() == pytest.approx(100 * first)
    png, svg = F.write_figure(fig, tmp_path / "prf")
    assert _is_png(png) and svg.read_text().lstrip().startswith("<?xml")


def test_importance_figure(tmp_path):
    imps = [{"run": classic_run("rf", s, "d"), "columns": ["planarity_" + s, "verticality_" + s, "height"],
             "features": ["planarity", "verticality", "height"],
             "impurity": {"planarity_" + s: 0.2, "verticality_" + s: 0.5, "height": 0.3},
             "permutation": {"planarity_" + s: {"mean": 0.01, "std": 0.002},
                             "verticality_" + s: {"mean": 0.2, "std": 0.01},
                             "height": {"mean": 0.1, "std": 0.01}}} for s in ("r1", "r2")]
    fig = F.importance_figure(imps, title="RF importance")
    ax = fig.get_axes()[0]
    assert ax.get_title() == "R1"
    assert [t.get_text() for t in ax.get_yticklabels()] == ["planarity", "height", "verticality"]
    assert F.write_figure(F.importance_figure(imps, "permutation"), tmp_path / "perm", ("png",))
    with pytest.raises(ValueError, match="no permutation importances"):
        F.importance_figure([{"run": classic_run("rf", "r1", "d"), "columns": ["a"], "features": ["a"],
                              "impurity": {"a": 1.0}, "permutation": None}], "permutation")


def test_topdown_figure(metrics, tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.random((5000, 2)) * [200, 100]
    truth = (xy[:, 0] // 70).astype(int)
    truth[:50] = -1
    best, worst = F.best_and_worst(metrics)
    assert best["overall_accuracy"] >= worst["overall_accuracy"]
    fig = F.topdown_figure(xy, truth, [(F.run_title(best), truth),
                                       (F.run_title(worst), rng.integers(0, 3, 5000))],
                           NAMES, max_points=2000, title="Ground truth, best, worst")
    axes = fig.get_axes()
    assert [a.get_title() for a in axes][0] == "(a) ground truth" and len(axes) == 3
    assert "OA " in axes[1].get_title()
    assert len(axes[0].collections[0].get_offsets()) == 2000   # thinned, seeded
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["building", "vegetation", "ground", "ignored / not predicted"]
    png, svg = F.write_figure(fig, tmp_path / "topdown")
    assert _is_png(png) and svg.stat().st_size < 2_000_000   # points rasterised inside the SVG
    with pytest.raises(ValueError, match="labels for 5000 points"):
        F.topdown_figure(xy, truth, [("bad", truth[:10])], NAMES)


def test_class_colours_are_distinct():
    colours = clouds.class_colours(["building", "vegetation", "ground", "car", "pole", "vegetation2"])
    assert colours[:3] == ["#d62728", "#2ca02c", "#8c6d31"] and len(set(colours)) == 6
    assert len(set(clouds.class_colours(["natural", "vegetation"]))) == 2   # one meaning, one list: apart
    own = clouds.class_colours(["kerb_stone", "hedge"])                      # names outside the table
    assert own == clouds.class_colours(["hedge", "kerb_stone"])[::-1]       # by name, not by place
    assert not set(own) & set(clouds.CLASS_COLOURS.values())


# --------------------------------------------------------------------------- issue 28: legible clouds

STREET = ["road", "road_marking", "natural", "building", "utility_line", "pole", "car", "fence",
          "sidewalk", "curb"]


def _cloud(n, size=(40.0, 25.0), seed=0):
    """Points covering a size[0] x size[1] m rectangle, a class per band across it."""
    rng = np.random.default_rng(seed)
    xyz = rng.random((n, 3)) * [*size, 5.0]
    truth = np.minimum((xyz[:, 0] / size[0] * len(STREET)).astype(int), len(STREET) - 1)
    pred = np.where(rng.random(n) < 0.8, truth, rng.integers(0, len(STREET), n))
    return xyz, truth, pred


def _figure(kind, n, size=(40.0, 25.0)):
    """One figure function on one labelled cloud of ``n`` points covering ``size`` (m)."""
    xyz, truth, pred = _cloud(n, size)
    if kind == "topdown":                                         # Figures 2.6-2.11
        return F.topdown_figure(xyz, truth, [("best", truth), ("worst", pred)], STREET)
    if kind == "points":                                          # 3.7 / 3.9: seven panels
        nets = [(f"net{i}", pred if i % 2 else truth) for i in range(6)]
        return chapter3.points_figure(xyz, truth, nets, STREET)
    renders = [(s, {"xyz": xyz, "truth": truth, "pred": p, "class_names": STREET})   # 4.5-4.10
               for s, p in (("D1", pred), ("D3", truth), ("D9", pred))]
    return chapter4.qualitative_figure(*chapter4.subset_panels(renders))


def painted(fig):
    """The rendered canvas's pixels that show a class colour (within 40 of one, in 0-255 RGB)
    of the figure's points: a faint, blended dot is not a covered pixel."""
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(np.int16)
    palette = {tuple(np.round(255 * c[:3]).astype(int)) for ax in fig.axes for coll in ax.collections
               for c in coll.get_facecolors()}
    near = np.zeros(rgb.shape[:2], bool)
    for colour in palette:
        near |= (np.abs(rgb - np.array(colour, np.int16)).sum(axis=2) <= 40)
    return near


def coverages(fig, inset=4):
    """Per point panel, the share of its plot area (inside its frame) that the points paint."""
    near = painted(fig)
    top, out = near.shape[0], []
    for ax in (a for a in fig.axes if a.collections):
        x0, y0, x1, y1 = ax.get_window_extent().extents
        out.append(float(near[int(top - y1) + inset:int(top - y0) - inset, int(x0) + inset:int(x1) - inset].mean()))
    return out


def _png_size(path):
    return struct.unpack(">II", path.read_bytes()[16:24])     # IHDR: width, height


@pytest.mark.parametrize("n", [1500, 15_000])     # a sparse and a dense cloud: the marker follows
@pytest.mark.parametrize("kind", ["topdown", "points", "qualitative"])
def test_cloud_figures_fill_their_panels(kind, n):
    fig = _figure(kind, n)
    covered = coverages(fig)
    assert len(covered) == len(fig.axes) and min(covered) >= 0.25, covered
    assert fig.axes[0].get_title() == "(a) ground truth"


def _strips(width, n_predictions, range_image=True):
    image = np.arange(64 * width).reshape(64, width) // 37 % len(STREET)
    preds = [(f"net{i}", image) for i in range(n_predictions)]
    return chapter3.strips_figure(image, preds, STREET, image + 1.0 if range_image else None)


@pytest.mark.parametrize("kind, shape", [("topdown", (40, 25)), ("points", (70, 22)),
                                         ("qualitative", (6, 20)), ("qualitative", (300, 20)),
                                         ("range", (512, 7)), ("range", (2048, 1))])
def test_figures_read_at_page_width_within_3_to_1(kind, shape, tmp_path):
    """The old Figure 3.7 (seven 3 : 1 panels in a row), 4.5 (6 x 20 m panels), a long street,
    range images narrow and wide (width, networks): each PNG is 16 cm wide at 300 dpi, at most
    3 : 1 either way, at most four panels a row; the SVG beside it."""
    fig = _strips(*shape) if kind == "range" else _figure(kind, 2000, shape)
    png, svg = F.write_figure(fig, tmp_path / "figure")
    width, height = _png_size(png)
    assert max(width, height) <= 3 * min(width, height), (width, height)
    assert width == int(16 / 2.54 * 300) and svg.read_text().lstrip().startswith("<?xml")
    assert len({round(ax.get_position().x0, 2) for ax in fig.axes}) <= 4


def test_range_images_keep_their_aspect_in_rows():
    image = np.arange(64 * 512).reshape(64, 512) % len(STREET)
    preds = [(n, image) for n in ("SegUNet3D", "SegNet", "U-Net")]
    fig = chapter3.strips_figure(image, preds, STREET, image * 1.0 + 1, title="Figure 3.6")
    fig.draw_without_rendering()
    axes = fig.axes
    assert [a.get_title(loc="left") for a in axes[:4]] == ["(a) ground truth", "(b) SegUNet3D",
                                                            "(c) SegNet", "(d) U-Net"]
    for ax in axes:
        box = ax.get_window_extent()
        assert box.width / box.height == pytest.approx(512 / 64, rel=0.03)   # square pixels
    assert len({round(a.get_position().x0, 3) for a in axes}) == 1            # one image a row
    assert len(fig.legends) == 1


def _drawn(fig, ax, name, names):
    """The hex colour of the points of class ``name`` in ``ax`` and of its legend entry."""
    legend = {t.get_text(): to_hex(h.get_facecolor()) for t, h in
              zip(fig.legends[0].get_texts(), fig.legends[0].legend_handles)}
    faces = {to_hex(c) for c in ax.collections[0].get_facecolors()}
    assert legend[name.replace("_", " ")] in faces
    return legend[name.replace("_", " ")]


def test_a_class_has_one_colour_across_figures_and_chapters():
    """Two figures of one dataset whose class lists come in different orders (a chapter 4
    render's, a chapter 3 frame's subset of them) draw a class in the same colour."""
    xyz, truth, pred = _cloud(3000)
    other = STREET[::-1][:8]                      # another order, two classes fewer
    remap = np.array([other.index(n) if n in other else -1 for n in STREET])
    renders = [("D1", {"xyz": xyz, "truth": truth, "pred": pred, "class_names": STREET})]
    panels, names = chapter4.subset_panels(renders)
    fig4 = chapter4.qualitative_figure(panels, names)
    fig3 = chapter3.points_figure(xyz, remap[truth], [("U-Net", remap[pred])], other)
    for name in ("car", "fence", "sidewalk", "curb"):
        assert _drawn(fig4, fig4.axes[0], name, names) == _drawn(fig3, fig3.axes[0], name, other), name
        assert clouds.class_colour(name) == _drawn(fig4, fig4.axes[0], name, names)


def test_every_dataset_entry_gets_its_classes_own_colours():
    """No two classes of a packaged dataset share a table colour: each keeps its name's colour
    (none falls back to a spare one), the same in every figure."""
    from pcss.datasets.registry import available, load_dataset

    for entry in available():
        for cmap in load_dataset(entry).class_maps.values():
            colours = clouds.class_colours(cmap.names)
            assert len(set(colours)) == len(colours), (entry, cmap.name)
            assert colours == [clouds.class_colour(n) for n in cmap.names], (entry, cmap.name)


def test_the_window_holds_every_class():
    rng = np.random.default_rng(0)
    xy = rng.random((20_000, 2)) * [300.0, 20.0]           # a 300 x 20 m street
    ids = np.zeros(len(xy), int)
    ids[(xy[:, 0] > 100) & (xy[:, 0] < 102)] = 1
    ids[(xy[:, 0] > 128) & (xy[:, 0] < 130)] = 2
    lo, hi, caption = clouds.class_window(xy, ids, 3)
    assert hi[0] - lo[0] == pytest.approx(60.0, rel=0.01) and lo[0] <= 100 and hi[0] >= 130
    assert caption.startswith("window x") and "300 × 20 m test area" in caption
    fig = F.topdown_figure(xy, ids, [("all road", np.zeros(len(xy), int))], ["road", "pole", "car"],
                           title="Figure 2.6")
    assert fig.get_suptitle().startswith("Figure 2.6; window x")
    _, _, caption = clouds.class_window(xy[xy[:, 0] < 70], ids[xy[:, 0] < 70], 3)
    assert caption == "whole test area, 70 × 20 m"          # 3.5 : 1, a crop would gain little
