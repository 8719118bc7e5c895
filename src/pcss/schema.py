"""Config validation (JSON Schema, with the schemas' defaults) and the package's own data files.

The built-in schemas, dataset entries, subsets configs and the thesis's reference tables ship
inside the package (``pcss/data/``) and are found with ``importlib.resources``, so a regular
``pip install`` works as the checkout does. Nothing here knows a stage.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from pcss.errors import ConfigError


def builtin(*parts: str) -> Path:
    """The path of a built-in data file or folder, e.g. ``builtin("schemas", "config.schema.yaml")``."""
    # Installed packages live on the file system (wheels are unpacked), so the Traversable is a
    # real path that Snakemake inputs and yaml can read directly.
    return Path(str(resources.files("pcss").joinpath("data", *parts)))


def load_schema(name: str) -> dict:
    """A built-in schema by name: ``config``, ``dataset``, ``classic``, ``ranking``, ``subsets``."""
    path = builtin("schemas", f"{name}.schema.yaml")
    if not path.is_file():
        raise ConfigError(f"no built-in schema {name!r} (looked for {path})")
    with open(path) as fh:
        return yaml.safe_load(fh)


def validate_against(schema: dict, document: Any, where: str) -> None:
    """Validate with jsonschema; raise ConfigError naming the file and each offending key path."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"  at {'/'.join(map(str, e.absolute_path)) or '<top>'}: {e.message}" for e in errors[:10]]
        raise ConfigError(f"{where} is invalid:\n" + "\n".join(lines))


def fill_defaults(schema: dict, document: dict) -> dict:
    """Top-level and nested object defaults from the schema (jsonschema does not apply them)."""
    out = dict(document)
    for key, sub in (schema.get("properties") or {}).items():
        if key not in out and "default" in sub:
            out[key] = sub["default"]
        if isinstance(out.get(key), dict) and sub.get("type") == "object":
            out[key] = fill_defaults(sub, out[key])
    return out


def validated(name: str, document: Any, where: str) -> dict:
    """``document`` checked against the built-in schema ``name``, defaults filled in."""
    schema = load_schema(name)
    validate_against(schema, document, where)
    return fill_defaults(schema, document)
