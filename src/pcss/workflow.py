"""The workflow's run configuration: the schemas with their defaults, and the shared checks.

The Snakefile calls ``validate_config`` before any job is planned: the schemas (the run's and
each stage section's), the datasets, their splits and class maps, the synthetic scenes' keys
and the neighbourhoods. Each stage then checks its own section when its rule file builds the
stage's one plan object at start-up, still before any job runs (``ClassicPlan`` in
classic.smk, ``ranking_plans`` in ranking_common.smk, ``report_sections`` for the Chapter 2
report); every message names the key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from typing import Any, Mapping

from pcss.datasets import synthetic as synth
from pcss.datasets.registry import check_name, load_dataset
from pcss.datasets.samples import absent_message, is_sample, missing_files
from pcss.errors import ConfigError
from pcss.features import registry
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.tiles import check_buffer
from pcss.report.tables import DEFAULT_SECTIONS, check_sections
from pcss.schema import fill_defaults, load_schema, validate_against, validated

# Sections with a schema of their own (pcss/data/schemas/<section>.schema.yaml), so each
# stage's options are described beside the others without one file holding every detail.
SECTIONS = ("classic", "ranking", "range", "points")


def validate_config(config: dict, where: str = "config") -> dict:
    """Validate a run config (schemas, registry entries, splits, class maps, synthetic keys,
    neighbourhoods; see the module docstring for the stages' own checks).

    Returns the config with defaults filled in. Exports ``PCSS_DATASETS_ROOT`` from
    ``datasets_root`` unless the environment already sets it.
    """
    schema = load_schema("config")
    validate_against(schema, config, where)
    config = fill_defaults(schema, config)
    for section in SECTIONS:
        if section in config:
            config[section] = validated(section, config[section], f"{where} ({section})")
    os.environ.setdefault("PCSS_DATASETS_ROOT", config["datasets_root"])
    for name, options in config["datasets"].items():
        check_name(name, f"{where}: datasets/{name}")   # a name, never a path (load_dataset takes both)
        ds = load_dataset(name, config["dataset_dirs"])
        for split in options.get("splits") or []:
            ds.parts(split)
        if options.get("class_map"):
            ds.class_map(options["class_map"])
    _check_synthetic_keys(config.get("synthetic") or {}, where)
    _check_features(config, where)
    return config


def leave_out_absent_samples(config: dict) -> tuple[dict, list[str], list[str]]:
    """The config without the real samples whose files are absent, the samples of the run
    (present or not), and one line per absent one.

    A sample (a registry entry with a ``sample`` section) is left out of every section keyed by
    dataset (``datasets``, ``features``, ``classic/experiments``, ``ranking/datasets``,
    ``range/experiments``, ``points/experiments``), so that
    its jobs are not planned and the rest of the run goes on. Decided from the files alone.
    """
    entries = {n: load_dataset(n, config["dataset_dirs"]) for n in config["datasets"]}
    samples = [n for n, ds in entries.items() if is_sample(ds)]
    absent = [n for n in samples if missing_files(entries[n])]
    if not absent:
        return config, samples, []
    messages = [absent_message(entries[n]) for n in absent]
    out = dict(config)
    out["datasets"] = {k: v for k, v in config["datasets"].items() if k not in absent}
    out["features"] = {k: v for k, v in config["features"].items() if k not in absent}
    for section, key in (("classic", "experiments"), ("ranking", "datasets"), ("range", "experiments"),
                         ("points", "experiments")):
        if config.get(section):
            kept = {k: v for k, v in (config[section].get(key) or {}).items() if k not in absent}
            if kept:
                out[section] = {**config[section], key: kept}
            else:                       # a stage with nothing left to do is left out whole
                out.pop(section)
    return out, samples, messages


def report_sections(config: dict, where: str = "config") -> list[dict[str, Any]]:
    """The Chapter 2 report sections of the config (``classic/report/thesis_tables``), checked."""
    report = (config.get("classic") or {}).get("report") or {}
    try:
        return check_sections(report.get("thesis_tables") or list(DEFAULT_SECTIONS))
    except ConfigError as exc:
        raise ConfigError(f"{where}: classic/{exc}") from None


def _check_features(config: dict, where: str) -> None:
    """Feature specs parse, name datasets of the run, and fit inside the tiles' buffers."""
    if config.get("feature_names") is not None:
        try:
            names = registry.resolve(config["feature_names"])
        except (KeyError, ValueError) as exc:
            raise ConfigError(f"{where}: feature_names: {exc}") from exc
        if "height_above_ground" in names:
            raise ConfigError(f"{where}: feature_names: height_above_ground is not computed per "
                              "tile (it needs the whole split's ground model): a classic experiment "
                              "with `height: above_ground` reads it from results/ground/")
    for name, specs in config["features"].items():
        if name not in config["datasets"]:
            raise ConfigError(f"{where}: features/{name}: {name!r} is not among the run's datasets")
        ds = load_dataset(name, config["dataset_dirs"])
        for text in specs:
            try:
                spec = Neighbourhood.parse(text)
            except ValueError as exc:
                raise ConfigError(f"{where}: features/{name}: {exc}") from exc
            if str(spec) != text:
                raise ConfigError(f"{where}: features/{name}: write {text!r} as {str(spec)!r} (its path form)")
            if ds.tiling.get("mode", "grid") == "grid":
                check_buffer(spec, float(ds.tiling["buffer"]), f"{where}: features/{name}: ")


def _check_synthetic_keys(synthetic: dict, where: str) -> None:
    classes = {"als": "AlsConfig", "mls": "MlsConfig", "frames": "FramesConfig"}
    for part, values in synthetic.items():
        known = {f.name for f in dataclasses.fields(getattr(synth, classes[part]))}
        unknown = sorted(set(values or {}) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {unknown} in synthetic/{part}; known: {sorted(known)}")


def run_splits(config: dict) -> list[tuple[str, str]]:
    """The (dataset, split) pairs a validated config converts."""
    pairs = []
    for name, options in config["datasets"].items():
        ds = load_dataset(name, config["dataset_dirs"])
        pairs.extend((name, split) for split in (options.get("splits") or list(ds.splits)))
    return pairs


def checkpoint_folder(base: str, settings: Mapping[str, Any]) -> str:
    """A training's checkpoint folder: ``base`` plus a digest of its settings. A killed job
    resumes from its own folder; a job rerun because a setting changed starts in a new one,
    instead of meeting the old training's checkpoint, which the loop rightly refuses."""
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:12]
    return f"{base}/{digest}"

