"""Qualitative point-cloud figures at page width: ground truth beside each method's labels.

Shared by Figures 2.6-2.11 (top views of a test area), 3.7 / 3.9 (a frame's points) and
4.5-4.10 (a test area per feature subset), and, for their colours, legend and page size, by the
range-image Figures 3.6 / 3.8:

- ``class_colours``: one colour per class *name* (``CLASS_COLOURS``), so a class looks the
  same in every panel, figure and chapter whatever the order of the list it comes in;
- ``cloud_figure``: panels in a grid of at most ``MAX_COLUMNS`` per row, (a) first, one shared
  legend, the figure drawn at the page's width (16 cm) and written at ``DPI``;
- the window: the whole test area, or where that is longer than ``MAX_ASPECT`` times its width,
  the shortest stretch holding every class of the ground truth; the caption names it;
- the marker: its size from the points' density on the page, so that a class region reads as
  a filled area (a fixed marker was right for one cloud only and faint for the rest).
"""

from __future__ import annotations

import math
import string
import textwrap
import zlib
from typing import Any, Sequence

import numpy as np

PAGE_WIDTH = 16 / 2.54      # in: figures are drawn at the text width they are read at
PAGE_HEIGHT = 22 / 2.54     # in: the tallest a figure may be, leaving the page room for a caption
DPI = 300                   # a print's resolution at that size
MAX_COLUMNS = 4
MAX_ASPECT = 3.0            # no figure (and no window) longer than 3 : 1 either way
HEAD = 0.22                 # in: a panel's title
MARGIN = 0.45               # in: the y tick labels left of the first column
GAP = 0.08                  # in: between two panels
FONT = 7                    # pt: text that reads at print size
WRAP = 100                  # characters of a title line at FONT + 1 pt across the page
IGNORED_COLOUR = "#d9d9d9"
IGNORED_LABEL = "ignored / not predicted"

# Colours by class name (lower case): red buildings, green vegetation, brown / grey ground as in
# the thesis, the rest chosen so that the classes of every dataset entry in the package differ
# (tests/report/test_figures.py checks it). Several names of one meaning share a colour.
_GROUPS = {
    "#d62728": ("building", "roof"), "#ff9896": ("facade",), "#843c39": ("wall", "other_ground"),
    "#2ca02c": ("vegetation", "high_vegetation", "natural", "tree", "tree_crown", "plants"),
    "#98df8a": ("low_vegetation", "grass"), "#bcbd22": ("bush", "shrub"),
    "#8c6d31": ("ground",), "#5b3a29": ("trunk", "tree_trunk", "log"), "#a6761d": ("mud",),
    "#636363": ("road", "impervious_surfaces"), "#969696": ("concrete",),
    "#f0e442": ("road_marking", "road_line", "road_lines"), "#c49c94": ("sidewalk",),
    "#393b79": ("curb", "other_vehicle", "tram_bus"), "#de9ed6": ("parking",),
    "#dbdb8d": ("terrain",), "#17becf": ("water", "utility_line", "power_line", "powerline"),
    "#9ecae1": ("puddle", "sky"), "#e7969c": ("rubble", "cone_stone"), "#6b6ecf": ("dynamic",),
    "#1f77b4": ("car", "vehicle", "vehicles"), "#aec7e8": ("truck",),
    "#9467bd": ("fence", "fences", "fence_hedge"), "#c5b0d5": ("barrier", "guard_rail", "motorcycle"),
    "#ff7f0e": ("pole", "column"), "#ffbb78": ("traffic_sign",), "#7b4173": ("traffic_light", "phantom",
                                                                              "motorcyclist"),
    "#e377c2": ("person", "pedestrian"), "#f7b6d2": ("rider", "bicyclist"),
    "#8c564b": ("bicycle", "bike"), "#637939": ("trashcan", "static", "street_furniture"),
    "#bd9e39": ("other",), "#b5cf6b": ("bridge",), "#5254a3": ("rail_track",),
    "#000000": ("unlabeled", "unclassified"),
}
CLASS_COLOURS = {name: colour for colour, names in _GROUPS.items() for name in names}
# Names outside the table: a colour of these (none of the table's) by the name's hash, the
# same in every figure
SPARE = ("#9c9ede", "#cedb9c", "#e7cb94", "#ad494a", "#d6616b", "#a55194", "#ce6dbd",
         "#3182bd", "#e6550d", "#31a354", "#756bb1", "#fd8d3c", "#74c476", "#9e9ac8", "#fdae6b")


def _key(name: Any) -> str:
    return str(name).strip().lower().replace(" ", "_").replace("-", "_").replace("/", "_")


def class_colour(name: Any) -> str:
    """A class name's own colour: the table's, or a spare one by the name's hash."""
    key = _key(name)
    return CLASS_COLOURS.get(key) or SPARE[zlib.crc32(key.encode()) % len(SPARE)]


def class_colours(class_names: Sequence[str]) -> list[str]:
    """One colour per class, by name (``class_colour``). Where two names of one list would share
    a colour the later one takes the next free spare: still the same in every figure of a dataset,
    whose figures all carry its class list."""
    out: list[str] = []
    for name in class_names:
        colour = class_colour(name)
        free = [c for c in SPARE if c not in out]
        if colour in out:
            start = zlib.crc32(_key(name).encode()) % len(free) if free else 0
            colour = free[start] if free else "#000000"
        out.append(colour)
    return out


def letter(i: int) -> str:
    """The thesis's panel letter of panel ``i``: (a) the ground truth, (b) the first method..."""
    return string.ascii_lowercase[i] if i < 26 else str(i + 1)


def lettered(titles: Sequence[str]) -> list[str]:
    return [f"({letter(i)}) {t}" for i, t in enumerate(titles)]


def canvas_figure(width: float, height: float, dpi: float):
    """A matplotlib Figure on its own Agg canvas (no pyplot, no global backend switch)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def page_figure(height: float, dpi: int = DPI):
    """A figure at the page's width, ``height`` kept within the page and within 3 : 1."""
    return canvas_figure(PAGE_WIDTH, float(np.clip(height, PAGE_WIDTH / MAX_ASPECT, PAGE_HEIGHT)), dpi)


def _legend_labels(class_names: Sequence[str]) -> list[str]:
    return [str(n).replace("_", " ") for n in class_names] + [IGNORED_LABEL]


def _legend_columns(labels: Sequence[str]) -> int:
    # a column: a swatch, spacing and the longest label at ~0.5 em a character
    width = 0.5 * FONT * max(map(len, labels)) + 3.5 * FONT
    return max(1, min(len(labels), int(PAGE_WIDTH * 72 // width)))


def legend_rows(class_names: Sequence[str]) -> int:
    labels = _legend_labels(class_names)
    return -(-len(labels) // _legend_columns(labels))


def class_legend(fig, class_names: Sequence[str], colours: Sequence[str]) -> None:
    """One legend under every panel: each class, then the ignored points' grey."""
    from matplotlib.patches import Patch

    labels = _legend_labels(class_names)
    handles = [Patch(color=c, label=t) for c, t in zip([*colours[:len(class_names)], IGNORED_COLOUR], labels)]
    fig.legend(handles=handles, loc="outside lower center", ncols=_legend_columns(labels),
               fontsize=FONT, frameon=False)


def suptitle(fig, title: str) -> None:
    if title:   # wrapped: a long caption must not run off the page
        fig.suptitle(textwrap.fill(title, WRAP), fontsize=FONT + 1)


def head_height(title: str, class_names: Sequence[str]) -> float:
    """in: the suptitle's lines and the legend's rows, around the panels."""
    lines = len(textwrap.wrap(title, WRAP)) if title else 0
    return 0.2 + 0.17 * lines + 0.16 * legend_rows(class_names)


# --------------------------------------------------------------------------- the window

def class_window(xy: np.ndarray, ids: np.ndarray, n_classes: int,
                 area: str = "test area") -> tuple[np.ndarray, np.ndarray, str]:
    """(low corner, high corner, caption) of the window the panels show.

    The whole ``area``, unless it is longer than ``MAX_ASPECT`` times its width and the shortest
    stretch along its length that holds a point of every class of the ground truth, widened to
    ``MAX_ASPECT`` times the width, leaves a quarter of it out: a long street would be a
    sliver at page width, and cropping less gains too little to lose the rest.
    """
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    hi = np.maximum(hi, lo + 0.01)      # a line or a point still gets a window
    ext = hi - lo
    whole = (lo, hi, f"whole {area}, {ext[0]:.0f} × {ext[1]:.0f} m")
    along = int(np.argmax(ext))
    if ext[along] <= MAX_ASPECT * ext[1 - along]:
        return whole
    a, b = _class_stretch(xy[:, along], ids, n_classes)
    half = max(b - a, MAX_ASPECT * ext[1 - along]) / 2
    if 2 * half >= 0.75 * ext[along]:
        return whole
    centre = float(np.clip((a + b) / 2, lo[along] + half, hi[along] - half))
    wlo, whi = lo.copy(), hi.copy()
    wlo[along], whi[along] = centre - half, centre + half
    return wlo, whi, (f"window {'xy'[along]} {wlo[along] - lo[along]:.0f}-{whi[along] - lo[along]:.0f} m "
                      f"of the {ext[0]:.0f} × {ext[1]:.0f} m {area}, the shortest holding every class")


def _class_stretch(t: np.ndarray, ids: np.ndarray, n_classes: int) -> tuple[float, float]:
    """The shortest interval of ``t`` holding a point of every class in ``ids``: from each
    start, the furthest of every class's next point at or after it."""
    valid = (ids >= 0) & (ids < n_classes)
    if not valid.any():
        return float(t.min()), float(t.max())
    starts = np.unique(t[valid])
    ends = np.full(len(starts), -np.inf)
    for c in np.unique(ids[valid]):
        pos = np.sort(t[ids == c])
        nxt = np.searchsorted(pos, starts)
        ends = np.maximum(ends, np.where(nxt < len(pos), pos[np.minimum(nxt, len(pos) - 1)], np.inf))
    best = int(np.argmin(ends - starts))
    return float(starts[best]), float(ends[best])


# --------------------------------------------------------------------------- the grid

def grid(n: int, aspect: float, head: float, max_columns: int = MAX_COLUMNS) -> tuple[int, int, float]:
    """(columns, rows, panel height in) of ``n`` panels of ``aspect`` (height / width) on one
    page: side by side as far as ``MAX_COLUMNS`` (a reader compares them), fewer columns where
    that makes the panels clearly (1.3 times) larger."""
    best = None
    for cols in range(min(n, max_columns, MAX_COLUMNS), 0, -1):
        rows = -(-n // cols)
        width = (PAGE_WIDTH - MARGIN - GAP * (cols - 1)) / cols
        height = min(width * aspect, (PAGE_HEIGHT - head) / rows - HEAD - GAP)
        if best is None or height ** 2 / aspect > 1.3 * best[2] ** 2 / aspect:
            best = (cols, rows, height)
    return best


def marker_size(ax, xy: np.ndarray) -> float:
    """Marker area (pt², square markers) from the points' density in ``ax`` on the page.

    The density is the lower quartile of the point counts of the occupied cells of a grid on
    the page, its cell grown until that count reaches 4 (a sparse cloud is not one point per
    cell): the sparser regions of a scan (a sidewalk beside the road) fill too, the denser
    overdraw. A side of 1.5 point spacings fills ~90 % of a region of random points."""
    width_pt = ax.get_window_extent().width * 72 / ax.figure.dpi
    pt_per_unit = width_pt / abs(np.diff(ax.get_xlim())[0])
    page = np.asarray(xy, np.float64)[:, :2] * pt_per_unit
    cell, count = 2.0, 1.0
    while len(page) and cell < 32:
        _, counts = np.unique(np.floor(page / cell).astype(np.int64), axis=0, return_counts=True)
        count = float(np.quantile(counts, 0.25))
        if count >= 4:
            break
        cell *= 2
    side = 1.5 * cell / math.sqrt(max(count, 1.0))
    return float(np.clip(side, 0.6, 8.0)) ** 2


# --------------------------------------------------------------------------- the figure

def cloud_figure(panels: Sequence[tuple[str, Any, Any]], class_names: Sequence[str], *,
                 max_points: int | None = None, seed: int = 0, title: str = "",
                 max_columns: int = MAX_COLUMNS, area: str = "test area"):
    """Top views by class, one panel per ``(title, xy, ids)`` (xy (n, 2+) in metres, ids (n,),
    anything outside 0..C-1 light grey), the first the ground truth: it sets the window. Each
    panel thinned to ``max_points`` (seeded) and drawn in random order (no class always on top).
    The window's caption (``area`` names what the points are of) ends ``title``."""
    if not panels:
        raise ValueError("no panels to draw")
    for name, xy, ids in panels:
        if np.shape(ids) != (len(xy),):
            raise ValueError(f"panel {name!r}: {len(ids)} labels for {len(xy)} points")
    colours = np.array(class_colours(class_names) + [IGNORED_COLOUR])
    first = np.asarray(panels[0][1], np.float64)[:, :2]
    lo, hi, where = class_window(first, np.asarray(panels[0][2]), len(class_names), area) if len(first) \
        else (np.zeros(2), np.ones(2), "no points")
    ext = hi - lo
    title = f"{title}; {where}" if title else where
    head = head_height(title, class_names)
    cols, rows, height, turn = _orientation(len(panels), ext, head, max_columns)
    fig = page_figure(rows * (height + HEAD + GAP) + head)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[len(panels):]:
        fig.delaxes(ax)
    for k, ax in enumerate(axes[:len(panels)]):
        _frame(ax, panels[k][0], lo, hi, turn, bottom=k + cols >= len(panels), left=k % cols == 0)
    class_legend(fig, class_names, colours)
    suptitle(fig, title)
    fig.draw_without_rendering()    # the panels' size on the page sets the markers'
    for ax, (_, xy, ids) in zip(axes, panels):
        _draw(ax, np.asarray(xy, np.float64)[:, :2] - lo, np.asarray(ids), hi - lo, turn, colours,
              max_points, seed)     # one seed: panels of the same points show the same ones
    return fig


def _orientation(n: int, ext, head: float, max_columns: int) -> tuple[int, int, float, bool]:
    """The grid of ``n`` panels of a window ``ext`` (m), turned 90° only where that makes the
    panels much (1.6 times) larger: a reader expects x across the page."""
    (c0, r0, h0) = grid(n, ext[1] / ext[0], head, max_columns)
    (c1, r1, h1) = grid(n, ext[0] / ext[1], head, max_columns)
    if h1 ** 2 * ext[1] / ext[0] > 1.6 * h0 ** 2 * ext[0] / ext[1]:
        return c1, r1, h1, True
    return c0, r0, h0, False


def _frame(ax, name: str, lo, hi, turn: bool, *, bottom: bool, left: bool) -> None:
    """A panel's title, limits and axis labels (metres from the window's corner); turned 90°
    (x down the page) where that makes a long window larger."""
    h, v = (1, 0) if turn else (0, 1)
    ax.set_xlim(0, hi[h] - lo[h])
    ax.set_ylim((hi[v] - lo[v], 0) if turn else (0, hi[v] - lo[v]))
    ax.set_aspect("equal")
    ax.set_title(name, fontsize=FONT + 1)
    ax.tick_params(labelsize=FONT - 1, labelbottom=bottom, labelleft=left, length=2)
    if bottom:
        ax.set_xlabel(_from_corner("xy"[h], lo[h]), fontsize=FONT)
    if left:
        ax.set_ylabel(_from_corner("xy"[v], lo[v]), fontsize=FONT)


def _from_corner(axis: str, origin: float) -> str:
    # UTM-sized tick labels would crowd the axes: metres from the window's corner
    if round(origin) == 0:
        return f"{axis} (m)"
    return f"{axis} {'-' if origin >= 0 else '+'} {abs(origin):.0f} (m)"


def _draw(ax, xy, ids, ext, turn: bool, colours, max_points, seed) -> None:
    inside = np.all((xy >= 0) & (xy <= ext), axis=1)
    xy, ids = xy[inside], ids[inside]
    idx = _thin(len(xy), max_points, seed)
    idx = idx[np.random.default_rng(seed).permutation(len(idx))]
    pts = xy[idx][:, ::-1] if turn else xy[idx]
    n = len(colours) - 1
    cid = np.where((ids < 0) | (ids >= n), n, ids)[idx]
    # opaque: a translucent dot over white reads as faint; density sets the size instead
    ax.scatter(pts[:, 0], pts[:, 1], c=colours[cid], s=marker_size(ax, pts) if len(pts) else 1.0,
               marker="s", linewidths=0, alpha=1.0, rasterized=True)


def _thin(n: int, max_points: int | None, seed: int) -> np.ndarray:
    if max_points is None or n <= max_points:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))
