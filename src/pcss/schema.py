"""Config validation (JSON Schema, with the schemas' defaults) and the package's own data files.

The built-in schemas, dataset entries, subsets configs and the thesis's reference tables ship
inside the package (``pcss/data/``) and are found with ``importlib.resources``, so a regular
``pip install`` works as the checkout does. Nothing here knows a stage.
"""

from __future__ import annotations

import copy
import functools
import json
import re
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import yaml

from pcss.errors import ConfigError


def builtin(*parts: str) -> Path:
    """The path of a built-in data file or folder, e.g. ``builtin("schemas", "config.schema.yaml")``."""
    # Installed packages live on the file system (wheels are unpacked), so the Traversable is a
    # real path that Snakemake inputs and yaml can read directly.
    return Path(str(resources.files("pcss").joinpath("data", *parts)))


# libyaml's parser where PyYAML has it: the workflow reads some 70 YAML files at start-up, in
# every cluster job again, and the pure-Python parser took most of that time.
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_yaml(fh) -> Any:
    """``yaml.safe_load``, with libyaml's parser where available (same documents, faster)."""
    return yaml.load(fh, Loader=_SAFE_LOADER)


def load_schema(name: str) -> dict:
    """A built-in schema by name: ``config``, ``dataset``, ``classic``, ``ranking``, ``subsets``."""
    # a copy of the one parse per process: callers may fill defaults into what they get
    return copy.deepcopy(_parsed_schema(name))


@functools.cache
def _parsed_schema(name: str) -> dict:
    path = builtin("schemas", f"{name}.schema.yaml")
    if not path.is_file():
        raise ConfigError(f"no built-in schema {name!r} (looked for {path})")
    with open(path) as fh:
        return load_yaml(fh)


def validate_against(schema: dict, document: Any, where: str, *, strict: bool = False) -> None:
    """Validate with jsonschema; raise ConfigError naming the file and each offending key path.

    ``strict``: an ``integer`` must be written as one (2048, not 2048.0) and a ``number`` be
    finite (no NaN or Infinity, which pass every bound), as pcss writes the JSON it reads back
    (model sidecars); a config's YAML may say 2048.0."""
    import jsonschema

    if schema.get("type") == "object" and not isinstance(document, dict):
        # named by its type alone: a text file given as a config is one long string, quoted
        # whole by jsonschema's message (the contents of /etc/passwd, say)
        raise ConfigError(f"{where} is invalid: expected a mapping of keys, got {_type_name(document)}")
    validator = (_strict_validator() if strict else jsonschema.Draft202012Validator)(schema)
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"  at {'/'.join(map(str, e.absolute_path)) or '<top>'}: {_clipped(e.message)}" for e in errors[:10]]
        raise ConfigError(f"{where} is invalid:\n" + "\n".join(lines))


def _type_name(value: Any) -> str:
    return {str: "a text", list: "a list", type(None): "an empty document", bool: "true or false",
            int: "a number", float: "a number"}.get(type(value), type(value).__name__)


def read_yaml(path: str | Path, what: str) -> Any:
    """The document of the YAML file ``path`` (a ``what``: "subsets config"); ConfigError naming
    the file, where its YAML breaks and why, quoting none of it (a wrong file given as a config
    may hold anything, a password file say)."""
    try:
        with open(path, encoding="utf-8") as fh:
            return load_yaml(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a {what}: not UTF-8 text") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = _clipped(str(getattr(exc, "problem", None) or type(exc).__name__), 100)
        raise ConfigError(f"{path}: not a {what}: not valid YAML{at} ({problem})") from None


def _strict_validator():
    import math

    import jsonschema

    base = jsonschema.Draft202012Validator
    types = base.TYPE_CHECKER.redefine_many({
        "integer": lambda _, v: isinstance(v, int) and not isinstance(v, bool),
        "number": lambda _, v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)})
    return jsonschema.validators.extend(base, type_checker=types)


def _clipped(message: str, limit: int = 300) -> str:
    """A message quoting a crafted value (a megabyte string) stays a line."""
    return message if len(message) <= limit else message[:limit] + "..."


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


# JSON that pcss wrote (metadata in a cloud, a model's sidecar or header) is still input: a file
# can be edited or crafted. These bounds keep a hostile document from exhausting the stack
# (json's recursive parser raises RecursionError near 1,000 levels) or the memory.
JSON_MAX_DEPTH = 32
JSON_MAX_BYTES = 16 * 2**20
_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def parse_json(raw: str | bytes, where: str, *, error: Callable[[str], Exception] = ConfigError,
               max_depth: int = JSON_MAX_DEPTH, max_bytes: int = JSON_MAX_BYTES) -> Any:
    """``raw`` parsed as JSON, or ``error(message)`` naming ``where`` when it is not JSON, is larger
    than ``max_bytes`` or nests deeper than ``max_depth`` (checked before parsing)."""
    data = raw.encode("utf-8", "surrogatepass") if isinstance(raw, str) else bytes(raw)
    if len(data) > max_bytes:
        raise error(f"{where}: {len(data):,} bytes of JSON, more than the {max_bytes:,} allowed")
    depth = json_depth(data)
    if depth > max_depth:
        raise error(f"{where}: JSON nested {depth} levels deep (at {nesting_path(data, max_depth)}), "
                    f"more than the {max_depth} allowed")
    try:
        return json.loads(data)
    except (ValueError, RecursionError) as exc:
        raise error(f"{where}: not valid JSON ({exc})") from None


_JSON_TOKEN = re.compile(rb'"(?:[^"\\]|\\.)*"|[\[\]{},]', re.DOTALL)


def nesting_path(data: bytes, depth: int) -> str:
    """The key path (``sampling/ratios/0``) of the first array or object nested deeper than
    ``depth`` in a JSON text, found without parsing it (the text may be too deep to parse)."""
    stack: list[list] = []                  # per open container: [is an object, key or index]
    for token in _JSON_TOKEN.finditer(data):
        t = token.group()
        if t in (b"{", b"["):
            if len(stack) == depth:
                break
            stack.append([t == b"{", None if t == b"{" else 0])
        elif t in (b"}", b"]"):
            if stack:
                stack.pop()
        elif t == b",":
            if stack:
                stack[-1][1] = None if stack[-1][0] else stack[-1][1] + 1
        elif stack and stack[-1][0] and stack[-1][1] is None:      # a string where a key goes
            stack[-1][1] = t[1:-1][:40].decode("utf-8", "replace")
    labels = [str(label) for _, label in stack]
    return "/".join(labels[:8] + ["..."] * (len(labels) > 8)) or "<top>"


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in a JSON text (its strings left out)."""
    import numpy as np

    skeleton = np.frombuffer(_JSON_STRING.sub(b'""', data), dtype=np.uint8)
    step = np.isin(skeleton, (ord("["), ord("{"))).astype(np.int64) - np.isin(skeleton, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))
