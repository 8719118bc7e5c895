"""Run configuration: schema validation with defaults, and cross-checks against the registry.

Everything a run will need is checked before any job starts, and every message names the key.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import yaml

from pcss.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIG_SCHEMA = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
# Sections with a schema file of their own (workflow/schemas/<section>.schema.yaml), so each
# stage's options are described beside the others without one file holding every detail.
SECTIONS = ("classic", "ranking")


def validate_against(schema: dict, document: Any, where: str) -> None:
    """Validate with jsonschema; raise ConfigError naming the file and each offending key path."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"  at {'/'.join(map(str, e.absolute_path)) or '<top>'}: {e.message}" for e in errors[:10]]
        raise ConfigError(f"{where} is invalid:\n" + "\n".join(lines))


def _fill_defaults(schema: dict, document: dict) -> dict:
    """Top-level and nested object defaults from the schema (jsonschema does not apply them)."""
    out = dict(document)
    for key, sub in (schema.get("properties") or {}).items():
        if key not in out and "default" in sub:
            out[key] = sub["default"]
        if isinstance(out.get(key), dict) and sub.get("type") == "object":
            out[key] = _fill_defaults(sub, out[key])
    return out


def load_schema(path: Path = CONFIG_SCHEMA) -> dict:
    with open(path) as fh:
        return yaml.safe_load(fh)


def validate_config(config: dict, where: str = "config") -> dict:
    """Validate a run config (schema, registry entries, splits, class maps, synthetic keys).

    Returns the config with defaults filled in. Exports ``PCSS_DATASETS_ROOT`` from
    ``datasets_root`` unless the environment already sets it.
    """
    schema = load_schema()
    validate_against(schema, config, where)
    config = _fill_defaults(schema, config)
    for section in SECTIONS:
        if section in config:
            sub = load_schema(CONFIG_SCHEMA.with_name(f"{section}.schema.yaml"))
            validate_against(sub, config[section], f"{where} ({section})")
            config[section] = _fill_defaults(sub, config[section])
    os.environ.setdefault("PCSS_DATASETS_ROOT", config["datasets_root"])
    from pcss.datasets.registry import DEFAULT_REGISTRY, load_dataset

    config.setdefault("registry", str(DEFAULT_REGISTRY))

    for name, options in config["datasets"].items():
        ds = load_dataset(name, config["registry"])
        for split in options.get("splits") or []:
            ds.parts(split)
        if options.get("class_map"):
            ds.class_map(options["class_map"])
    _check_synthetic_keys(config.get("synthetic") or {}, where)
    _check_features(config, where)
    from pcss.classic.config import check_classic

    check_classic(config, where)
    return config


def _check_features(config: dict, where: str) -> None:
    """Feature specs parse, name datasets of the run, and fit inside the tiles' buffers."""
    from pcss.datasets.registry import load_dataset
    from pcss.features import registry
    from pcss.features.neighbourhoods import Neighbourhood
    from pcss.features.tiles import check_buffer

    if config.get("feature_names") is not None:
        try:
            registry.resolve(config["feature_names"])
        except (KeyError, ValueError) as exc:
            raise ConfigError(f"{where}: feature_names: {exc}") from exc
    for name, specs in config["features"].items():
        if name not in config["datasets"]:
            raise ConfigError(f"{where}: features/{name}: {name!r} is not among the run's datasets")
        ds = load_dataset(name, config["registry"])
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
    from pcss.datasets import synthetic as synth

    classes = {"als": "AlsConfig", "mls": "MlsConfig", "frames": "FramesConfig"}
    for part, values in synthetic.items():
        known = {f.name for f in dataclasses.fields(getattr(synth, classes[part]))}
        unknown = sorted(set(values or {}) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {unknown} in synthetic/{part}; known: {sorted(known)}")


def run_splits(config: dict) -> list[tuple[str, str]]:
    """The (dataset, split) pairs a validated config converts."""
    from pcss.datasets.registry import load_dataset

    pairs = []
    for name, options in config["datasets"].items():
        ds = load_dataset(name, config["registry"])
        pairs.extend((name, split) for split in (options.get("splits") or list(ds.splits)))
    return pairs
