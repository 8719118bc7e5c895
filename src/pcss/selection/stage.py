"""The ranking stage on a run's files (thesis Chapter 4, first half), as the workflow runs it.

The run config's ``ranking:`` section (the built-in ``ranking`` schema) names, per dataset, a
subsets config (a built-in name or a path), the split(s) whose
feature tables are scored, the neighbourhood and the splits whose subset tables are written.
:func:`ranking_plans` checks it against the rest of the run config at start-up; the functions
below are the steps the workflow's jobs call:

``score_feature_sets``  the scored split(s)' core points (optionally a seeded sample) ->
                        method -> Scores, and what was read (``write_scoring``);
``select_from_files``   scores + the subsets config -> selections, resolved subsets, notes;
``materialise_split``   one subset's per-point input tables for one split, one Parquet per
                        tile (row-aligned with the tile), plus a manifest.

Only core points (``core == 1``) are scored: a tile's buffer rows repeat points of its
neighbours and have no features of their own. Nothing here knows of Snakemake.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa

from pcss.datasets.registry import load_dataset
from pcss.errors import CloudFormatError, ConfigError
from pcss.features.columns import spec_columns
from pcss.features.reader import read_tile_points
from pcss.features.sets import read_feature_manifest
from pcss.io.atomic import write_json
from pcss.results.ranking import read_selections, write_selections
from pcss.schema import validated
from pcss.selection.config import SubsetsConfig, load_subsets_config
from pcss.selection.data import Scores
from pcss.selection.files import materialise_subset, read_scores_json, write_scores_json, write_subsets_json
from pcss.selection.scorers import score
from pcss.selection.select import Selection
from pcss.selection.subsets import ResolvedSubset, resolve_subsets, select_features, thesis_differences

log = logging.getLogger(__name__)

CORE = "core"
# Cloud-tile columns copied into every subset table after the label: whether a row is a core
# point of its tile (1) or buffer (0), so a network job trains and scores each point once.
SUBSET_KEEP = (CORE,)
# The scorer settings that set a number of threads (the job's threads fill them in).
THREAD_SETTINGS = {"relieff": "workers", "rf": "jobs"}


# --- the plan: config checks -------------------------------------------------------------------


@dataclass(frozen=True)
class RankingPlan:
    """One dataset's ranking, with every default of the ranking section filled in."""

    dataset: str
    subsets: SubsetsConfig
    neighbourhood: str
    score_on: tuple[str, ...]
    materialise: tuple[str, ...]
    max_points: int | None
    seed: int
    fill_undefined: float | None

    @property
    def subsets_file(self) -> str:
        return self.subsets.source

    @property
    def methods(self) -> tuple[str, ...]:
        return self.subsets.methods

    @property
    def subset_names(self) -> tuple[str, ...]:
        return tuple(self.subsets.subsets)


def _run_split_names(config: Mapping[str, Any], name: str) -> list[str]:
    options = config["datasets"][name] or {}
    if options.get("splits"):
        return list(options["splits"])
    return list(load_dataset(name, config.get("dataset_dirs")).splits)


def ranking_plans(config: Mapping[str, Any], where: str = "config") -> dict[str, RankingPlan]:
    """The plan of every dataset of the ranking section; ConfigError naming the key otherwise.

    Checks: the dataset is in the run; its subsets config loads (schema and cross-checks) and is
    that dataset's; the neighbourhood is the subsets config's and among the dataset's
    ``features:`` specs; the run computes every scored feature column; the splits are splits
    of the run.
    """
    section = validated("ranking", config["ranking"], f"{where} (ranking)") if config.get("ranking") else {}
    plans = {}
    for name, entry in (section.get("datasets") or {}).items():
        entry = entry or {}
        key = f"{where}: ranking/datasets/{name}"
        if name not in config["datasets"]:
            raise ConfigError(f"{key}: {name!r} is not among the run's datasets {sorted(config['datasets'])}")
        subsets = load_subsets_config(entry.get("subsets") or name)
        if subsets.dataset != name:
            raise ConfigError(f"{key}/subsets: {subsets.source} is the subsets config of {subsets.dataset!r}, "
                              f"not of {name!r}")
        spec = entry.get("neighbourhood") or subsets.neighbourhood
        if spec != subsets.neighbourhood:
            raise ConfigError(f"{key}/neighbourhood: {spec!r}, but {subsets.source} scores the columns of "
                              f"{subsets.neighbourhood!r}; use that spec or a subsets config for {spec!r}")
        computed = (config.get("features") or {}).get(name) or []
        if spec not in computed:
            raise ConfigError(f"{key}/neighbourhood: {spec!r} is not among features/{name} {computed}; "
                              f"add it there so its feature tables are computed")
        missing = sorted(set(subsets.feature_columns) - set(spec_columns(spec, config.get("feature_names"))))
        if missing:
            raise ConfigError(f"{key}: {subsets.source} scores column(s) {missing}, which the feature stage "
                              f"does not write for {spec} (check feature_names and the subsets config's "
                              f"features / column_suffix)")
        splits = _run_split_names(config, name)
        score_on = tuple(entry.get("score_on") or ["train"])
        materialise = tuple(entry.get("materialise") or splits)
        for what, chosen in (("score_on", score_on), ("materialise", materialise)):
            unknown = [s for s in chosen if s not in splits]
            if unknown:
                raise ConfigError(f"{key}/{what}: split(s) {unknown} are not among the run's splits of "
                                  f"{name} {splits}")
        seed = entry.get("seed")
        plans[name] = RankingPlan(
            dataset=name, subsets=subsets, neighbourhood=spec, score_on=score_on,
            materialise=materialise, max_points=entry.get("max_points"),
            seed=int(config.get("seed", 0) if seed is None else seed),
            fill_undefined=entry.get("fill_undefined"))
    return plans


def thread_overrides(methods: Sequence[str], threads: int) -> dict[str, dict[str, int]]:
    """Scorer settings that use `threads` threads (ReliefF's kd-tree queries, the forest)."""
    return {m: {THREAD_SETTINGS[m]: int(threads)} for m in methods if m in THREAD_SETTINGS}


# --- scoring ------------------------------------------------------------------------------------


def _pairs(manifests: Sequence[str | Path]) -> list[tuple[str, str]]:
    pairs = []
    for manifest in manifests:
        feats, tiles = read_feature_manifest(manifest)
        pairs += list(zip(feats, tiles))
    if not pairs:
        raise CloudFormatError(None, f"no tiles in the feature manifests {list(map(str, manifests))}")
    return pairs


def read_core_points(manifests: Sequence[str | Path], columns: Sequence[str], label: str = "class", *,
                     max_points: int | None = None, seed: int = 0) -> tuple[pa.Table, np.ndarray, dict]:
    """The feature columns and classes of the core points of every tile of the manifests
    (``pcss.features.reader``).

    With `max_points`, a seeded uniform sample of that many core points (without replacement,
    over all tiles together); tiles are read one at a time, and only the sample is kept.
    Returns (features, classes, what was read).
    """
    pairs = _pairs(manifests)
    # First the core counts (the tiles' label and core columns only), so that with a sample
    # each tile's features are read once and only its sampled rows are kept.
    counts = [len(read_tile_points(feat_path, tile, [], label=label)) for feat_path, tile in pairs]
    total = sum(counts)
    sampled = max_points is not None and max_points < total
    if sampled:
        picks = np.sort(np.random.default_rng(seed).choice(total, size=max_points, replace=False))
        bounds = np.cumsum([0, *counts])
    tables, classes, rows = [], [], 0
    for i, (feat_path, tile) in enumerate(pairs):
        points = read_tile_points(feat_path, tile, columns, label=label)
        rows += points.tile_rows
        chosen = picks[(picks >= bounds[i]) & (picks < bounds[i + 1])] - bounds[i] if sampled \
            else np.arange(len(points))
        tables.append(points.table().take(pa.array(chosen)))
        classes.append(points.classes[chosen])
    info = {"tiles": len(pairs), "rows": rows, "core_points": total,
            "read_points": int(sum(len(c) for c in classes)), "max_points": max_points,
            "seed": seed if sampled else None, "manifests": [str(m) for m in manifests]}
    log.info("read %d of %d core points (%d rows with buffer) from %d tiles", info["read_points"], total,
             rows, len(pairs))
    return pa.concat_tables(tables), np.concatenate(classes), info


def score_feature_sets(manifests: Sequence[str | Path], columns: Sequence[str],
                       scorers: Mapping[str, Mapping[str, Any] | None], *, label: str = "class",
                       ignore_class: int | None = -1, threads: int = 1, max_points: int | None = None,
                       seed: int = 0) -> tuple[dict[str, Scores], dict]:
    """Score `columns` of the manifests' core points with every scorer (name -> settings).

    Returns (method -> Scores, a record of what was read and how long each scorer took).
    """
    table, classes, info = read_core_points(manifests, columns, label, max_points=max_points, seed=seed)
    methods = list(scorers)
    overrides = thread_overrides(methods, threads)
    rankings, seconds = {}, {}
    for method in methods:
        settings = {**(scorers[method] or {}), **overrides.get(method, {})}
        start = time.perf_counter()
        rankings.update(score(table, classes, [method], {method: settings}, columns=columns,
                              ignore_class=ignore_class, source=info["manifests"]))
        seconds[method] = round(time.perf_counter() - start, 3)
        log.info("%s: %.1f s; best %s", method, seconds[method], rankings[method].ranked()[0])
    info = {**info, "label": label, "ignore_class": ignore_class, "columns": list(columns),
            "seconds": seconds, "methods": {m: r.summary() for m, r in rankings.items()}}
    return rankings, info


def write_scoring(scores_path: str | Path, info_path: str | Path, rankings: Mapping[str, Scores],
                  info: Mapping[str, Any]) -> None:
    """scores JSON (method -> {feature -> score}, as ``pcss rank``) and its record beside it."""
    write_scores_json(scores_path, rankings)
    write_json(info_path, dict(info), indent=1)


def read_scoring(scores_path: str | Path, info_path: str | Path | None = None) -> dict[str, Scores]:
    """Scores back from the two files (points, left-out counts and settings from the record)."""
    raw = read_scores_json(scores_path)
    summaries = {}
    if info_path is not None:
        try:
            summaries = json.loads(Path(info_path).read_text()).get("methods") or {}
        except (OSError, ValueError) as exc:
            raise CloudFormatError(info_path, f"not a readable scoring record ({exc})") from exc
    out = {}
    for method, values in raw.items():
        s = summaries.get(method) or {}
        out[method] = Scores(method, values, int(s.get("points", 0)), int(s.get("undefined", 0)),
                             int(s.get("ignored", 0)), dict(s.get("params") or {}))
    return out


# --- selection and subsets ----------------------------------------------------------------------


@dataclass(frozen=True)
class Chosen:
    rankings: dict[str, Scores]
    selections: dict[str, Selection]
    subsets: dict[str, ResolvedSubset]
    notes: list[str]


def select_from_files(config: SubsetsConfig, scores_path: str | Path,
                      info_path: str | Path | None = None) -> Chosen:
    """Selections, resolved subsets and thesis differences from a written ranking."""
    rankings = read_scoring(scores_path, info_path)
    missing = [m for m in config.methods if m not in rankings]
    if missing:
        raise CloudFormatError(scores_path, f"no ranking for scorer(s) {missing} of {config.source}; "
                                            f"rerun the scoring")
    selections = select_features(config, rankings)
    resolved = resolve_subsets(config, selections, rankings)
    notes = thesis_differences(config, selections)
    for note in notes:
        log.warning("%s: differs from the thesis: %s", config.dataset, note)
    return Chosen(rankings, selections, resolved, notes)


def write_selection_json(path: str | Path, selections: Mapping[str, Selection]) -> None:
    write_selections(path, {m: s.as_dict() for m, s in selections.items()})


def read_selection_json(path: str | Path) -> dict[str, Selection]:
    return {m: Selection(d["method"], d["mode"], tuple(d["ranked"]), tuple(d["selected"]), d["threshold"])
            for m, d in read_selections(path).items()}


def write_chosen(selection_path: str | Path, subsets_path: str | Path, config: SubsetsConfig,
                 chosen: Chosen) -> None:
    write_selection_json(selection_path, chosen.selections)
    write_subsets_json(subsets_path, config, chosen.subsets, chosen.selections, chosen.rankings, chosen.notes)


def resolved_from_dict(name: str, d: Mapping[str, Any]) -> ResolvedSubset:
    """The inverse of ``ResolvedSubset.as_dict``."""
    return ResolvedSubset(name, tuple(d["terms"]), tuple(d["cloud_columns"]), tuple(d["feature_columns"]))


def read_subsets_json(path: str | Path) -> dict[str, ResolvedSubset]:
    """name -> ResolvedSubset from a subsets JSON."""
    try:
        document = json.loads(Path(path).read_text())
        return {name: resolved_from_dict(name, d) for name, d in document["subsets"].items()}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CloudFormatError(path, f"not a readable subsets JSON ({exc})") from exc


def subset_of(path: str | Path, name: str) -> ResolvedSubset:
    subsets = read_subsets_json(path)
    if name not in subsets:
        raise CloudFormatError(path, f"no subset {name!r} (has {list(subsets)})")
    return subsets[name]


# --- subset tables ------------------------------------------------------------------------------

SUBSET_MANIFEST = "manifest.json"


def materialise_split(subset: ResolvedSubset, feature_manifest: str | Path, out_dir: str | Path, *,
                      label: str = "class", fill_undefined: float | None = None,
                      keep: Sequence[str] = SUBSET_KEEP, info: Mapping[str, Any] | None = None) -> dict:
    """One subset's input table per tile of a split (``<out_dir>/<tile>.parquet``, row-aligned
    with the tile: its columns, the label, then ``core``), and ``<out_dir>/manifest.json``
    pairing each with its tile and feature table. One tile in memory at a time."""
    feats, tiles = read_feature_manifest(feature_manifest)
    out_dir = Path(out_dir)
    entries = []
    for feat, tile in zip(feats, tiles):
        target = out_dir / f"{Path(tile).stem}.parquet"
        table = materialise_subset(subset, tile, feat if subset.feature_columns else None, target,
                                   label=label, fill_undefined=fill_undefined, keep=keep)
        core = int(np.asarray(table.column(CORE)).astype(bool).sum()) if CORE in table.column_names \
            else table.num_rows
        entries.append({"table": str(target), "tile": tile, "features": feat, "points": table.num_rows,
                        "core_points": core})
    manifest = {**dict(info or {}), "subset": subset.name, "terms": list(subset.terms),
                "columns": list(subset.columns), "label": label,
                "keep": [c for c in keep], "fill_undefined": fill_undefined,
                "points": sum(e["points"] for e in entries),
                "core_points": sum(e["core_points"] for e in entries), "tiles": entries}
    write_json(out_dir / SUBSET_MANIFEST, manifest, indent=1)
    return manifest


def read_subset_manifest(path: str | Path) -> dict:
    """A subset manifest (a folder written by :func:`materialise_split`, or its manifest.json)."""
    path = Path(path)
    if path.is_dir():
        path = path / SUBSET_MANIFEST
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CloudFormatError(path, f"not a readable subset manifest ({exc})") from exc
