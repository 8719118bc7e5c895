"""Trained classic models on disk: the pipeline plus what is needed to use it on a new cloud.

The format (``pcss-classic-model``, format version 2, extension ``.pcssmodel``)
-------------------------------------------------------------------------------

A zip archive (deflate, level 3) of two entries:

``header.json``      format name and version, the pcss / scikit-learn / numpy versions that
                     wrote it, the ordered feature columns the model was trained on, the class
                     names, the neighbourhood spec string(s) those columns need (so that
                     ``pcss predict`` can compute exactly those features), the feature names,
                     and the free metadata its writer passed (the workflow's: normalisation
                     mode and training statistics, LAS codes, timings...), JSON-safe (NaN and
                     infinities are null, tuples lists, as in the info JSON beside each model);
``pipeline.pickle``  the fitted scikit-learn Pipeline, pickled (protocol 5).

``unzip -p rf.pcssmodel header.json`` shows the header.

Loading executes nothing of the file's choosing
-----------------------------------------------

A pickle names callables (globals) that unpickling calls with arguments from the file (REDUCE,
NEWOBJ), and BUILD then calls the new object's ``__setstate__`` (or updates its ``__dict__``
and sets attributes). Given ``os.system`` or ``builtins.exec`` that runs any code. The pipeline
is therefore read only through ``_TrustedUnpickler``, whose ``find_class`` admits the exact
(module, name) pairs of ``TRUSTED`` and refuses every other one (no dotted names, no aliases)
with a ValueError naming the file and the refused name, before anything named is called.
The header is plain JSON, read as input: bounded in size and nesting before it is parsed
(``pcss.schema.parse_json``), then checked against ``classic_model.schema.yaml`` and for what a
schema cannot say (``_check_header``: neighbourhoods that read and stay bounded, and give every
feature column; features of the registry, whose columns are the feature columns; one LAS code
per class; the header and the pipeline each once in the archive), before the pipeline is read. Format 1 files (joblib
pickles, not zip archives) and any other file that is not a zip archive are refused from their
first bytes, never unpickled.

Why the allowlist is safe. The objects a crafted pickle can build are plain data (numbers,
strings, bytes, lists, tuples, dicts, sets) and what the callables of ``TRUSTED`` return; the
only code it can have run is those callables (with arguments it chooses: such objects again)
and the methods pickle itself calls on such objects (``__setstate__``, ``__setitem__``,
``append``/``extend``, attribute setting), all of classes in ``TRUSTED``. So every entry must be
harmless whatever it is called with, and must not reach a callable that is not itself built
from the file (no name lookup: ``getattr``, ``importlib``, ``builtins.__import__``, ``eval``/
``exec``, ``operator.*``/``functools.partial`` that call or fetch what they are given, ``os``,
``subprocess``, file or network I/O). The entries:

- the estimators and containers (Pipeline, StandardScaler, LabelBinarizer, the eight
  classifiers of ``pcss.classic.classifiers``, DecisionTreeClassifier inside the forest, the
  MLP's Adam/SGD optimisers, SGD's loss objects): calling one stores its arguments as
  parameters; their ``__setstate__`` (scikit-learn's ``BaseEstimator``'s, or the Cython loss
  classes') assigns attributes and warns on a version mismatch. No I/O, no lookup by name.
- ``numpy.dtype``, ``numpy.ndarray``, ``numpy._core.multiarray._reconstruct`` / ``scalar``,
  ``numpy._core.numeric._frombuffer``: numpy's array and scalar reconstruction. They build
  arrays from bytes with numpy's own checks (sizes must match; an object array cannot be
  made from bytes, only from a list of already-built objects).
- ``MT19937`` and ``numpy.random._pickle``'s two helpers (the MLP keeps a RandomState). The
  helpers call a bit-generator argument, so they are replaced by narrow versions that accept
  only MT19937 (``_bit_generator``, ``_random_state``).
- ``sklearn.tree._tree.Tree`` (replaced by ``_tree``: its arguments are checked before the
  compiled constructor sees them), KDTree / BallTree and the Euclidean, Manhattan, Chebyshev
  and Minkowski metrics, whose pickles use ``newObj(cls) = cls.__new__(cls)``: replaced by
  ``_new_object``, which builds only those five classes.

The compiled trees (decision trees, KDTree, BallTree) follow node and index arrays without
bounds checks when predicting, so after loading ``_check_structure`` verifies every such array
(children after their parent and inside the tree, split features inside the model's columns,
sample indices inside the data) and that every estimator's width is the model's: a crafted
index cannot make prediction read outside an array. What remains is what numpy's and
scikit-learn's own unpickling code does with inconsistent input (it raises on what it checks;
a file can still make loading slow or large), and the trust in scikit-learn and numpy that
running them at all needs. ``save_model`` refuses a model holding any type outside
``TRUSTED`` (a classifier pcss does not build), so that no model is written that pcss would
not open.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from pcss.errors import ConfigError
from pcss.features.columns import radius_spec, split_column
from pcss.features.neighbourhoods import Neighbourhood
from pcss.io.atomic import atomic_path, json_safe
from pcss.io.inputs import file_problem
from pcss.schema import load_schema, parse_json, validate_against

FORMAT = "pcss-classic-model"
FORMAT_VERSION = 2
SUFFIX = ".pcssmodel"
HEADER = "header.json"
PIPELINE = "pipeline.pickle"
PICKLE_PROTOCOL = 5
_ZIP_MAGIC = b"PK\x03\x04"
_HEADER_LIMIT = 16 << 20      # bytes of header JSON read at most
# The neighbourhoods are computed on every cloud the model labels: these bound their cost.
MAX_NEIGHBOURS = 10_000
MAX_DISTANCE = 20.0           # metres

# (module -> names) that a model file's pickle may name; see the module docstring.
TRUSTED: dict[str, frozenset[str]] = {m: frozenset(n.split()) for m, n in {
    "numpy": "dtype ndarray",
    "numpy._core.multiarray": "_reconstruct scalar",
    "numpy._core.numeric": "_frombuffer",
    "numpy.random._mt19937": "MT19937",
    "numpy.random._pickle": "__randomstate_ctor __bit_generator_ctor",          # narrowed
    "sklearn.pipeline": "Pipeline",
    "sklearn.preprocessing._data": "StandardScaler",
    "sklearn.preprocessing._label": "LabelBinarizer",
    "sklearn.discriminant_analysis": "LinearDiscriminantAnalysis",
    "sklearn.ensemble._forest": "RandomForestClassifier",
    "sklearn.tree._classes": "DecisionTreeClassifier",
    "sklearn.tree._tree": "Tree",                                               # narrowed
    "sklearn.naive_bayes": "GaussianNB",
    "sklearn.linear_model._logistic": "LogisticRegression",
    "sklearn.linear_model._stochastic_gradient": "SGDClassifier",
    "sklearn.linear_model._sgd_fast": "Hinge SquaredHinge ModifiedHuber EpsilonInsensitive "
                                      "SquaredEpsilonInsensitive",
    "sklearn._loss._loss": "CyHalfBinomialLoss CyHalfSquaredError CyHuberLoss",
    "sklearn.neural_network._multilayer_perceptron": "MLPClassifier",
    "sklearn.neural_network._stochastic_optimizers": "AdamOptimizer SGDOptimizer",
    "sklearn.neighbors._classification": "KNeighborsClassifier",
    "sklearn.neighbors._kd_tree": "KDTree newObj",                              # newObj narrowed
    "sklearn.neighbors._ball_tree": "BallTree newObj",
    "sklearn.metrics._dist_metrics": "EuclideanDistance64 ManhattanDistance64 ChebyshevDistance64 "
                                     "MinkowskiDistance64 newObj",
}.items()}
_METRICS = "sklearn.metrics._dist_metrics"
_NEW_OBJECT = {("sklearn.neighbors._kd_tree", "KDTree"), ("sklearn.neighbors._ball_tree", "BallTree")} \
    | {(_METRICS, n) for n in TRUSTED[_METRICS] if n != "newObj"}


@dataclass
class SavedModel:
    """What ``load_model`` returns."""

    pipeline: Any
    feature_columns: list[str]
    class_names: list[str]
    neighbourhoods: list[str]
    features: list[str]
    metadata: dict[str, Any] = field(default_factory=dict)
    pcss_version: str | None = None


class _ModelFileError(ValueError):
    """A refusal that already names the file."""


class _Refused(pickle.UnpicklingError):
    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


def _trusted(module: str, name: str) -> bool:
    return "." not in name and name in TRUSTED.get(module, ())


def _is_global(obj) -> bool:
    """Whether pickle writes ``obj`` by name (a class or a function)."""
    import types

    return isinstance(obj, (type, types.FunctionType, types.BuiltinFunctionType)) \
        or type(obj).__name__ == "cython_function_or_method"


class _TrustedPickler(pickle.Pickler):
    """A Pickler that refuses to write a class or function a model file may not name."""

    def reducer_override(self, obj):
        if _is_global(obj):
            module, name = getattr(obj, "__module__", None), getattr(obj, "__qualname__", "?")
            if not _trusted(str(module), name):
                raise ValueError(f"the model holds {module}.{name}, which a pcss classic model file "
                                 f"cannot hold (not in pcss.classic.model_io.TRUSTED)")
        return NotImplemented


def save_model(path: str | Path, model, feature_columns: Sequence[str], class_names: Sequence[str],
               metadata: Mapping[str, Any] | None = None, *,
               neighbourhoods: Sequence[str] | str | None = None) -> Path:
    """Write the model atomically (format 2, see the module docstring); returns the path.

    ``metadata`` must be JSON-like (numpy values are converted; NaN and infinities become null).
    """
    import sys

    import pcss

    columns = [str(c) for c in feature_columns]
    n_in = getattr(model, "n_features_in_", None)
    if n_in is not None and n_in != len(columns):
        raise ValueError(f"model was fitted on {n_in} features, {len(columns)} column names given")
    if isinstance(neighbourhoods, str):
        neighbourhoods = [neighbourhoods]
    nbhd = list(neighbourhoods) if neighbourhoods is not None else radius_spec(columns)
    versions = {f"{m}_version": getattr(sys.modules.get(m), "__version__", None)
                for m in ("sklearn", "numpy")}
    header = json_safe({
        "format": FORMAT, "format_version": FORMAT_VERSION, "pcss_version": pcss.__version__,
        **versions, "pickle_protocol": PICKLE_PROTOCOL, "feature_columns": columns,
        "class_names": [str(c) for c in class_names], "neighbourhoods": nbhd,
        "features": list(dict.fromkeys(split_column(c)[0] for c in columns)),
        "metadata": dict(metadata or {}),
    })
    text = json.dumps(header, indent=1, allow_nan=False)   # a TypeError names what is not JSON
    path = Path(path)
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=3) as zf:
            zf.writestr(HEADER, text)
            with zf.open(PIPELINE, "w", force_zip64=True) as f:
                _TrustedPickler(f, protocol=PICKLE_PROTOCOL).dump(model)
    return path


def load_model(path: str | Path) -> SavedModel:
    """Read a model written by ``save_model``, executing nothing the file names outside
    ``TRUSTED``; ValueError naming the file if it is not one (OSError if it cannot be read)."""
    problem = file_problem(path)   # before open(): a named pipe would wait for a writer forever
    if problem is not None:
        raise _ModelFileError(f"{path}: cannot load the model: {problem}")
    with open(path, "rb") as f:
        head = f.read(len(_ZIP_MAGIC))
        if head != _ZIP_MAGIC:
            raise _ModelFileError(_not_an_archive(path, head))
        f.seek(0)
        try:
            with zipfile.ZipFile(f) as zf:
                header = _read_header(zf, path)
                with zf.open(PIPELINE) as entry:
                    pipeline = _unpickle(entry, path)
                    entry.read()                  # to the end: zipfile checks the CRC there
        except _ModelFileError:
            raise
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, KeyError, ValueError,
                NotImplementedError) as exc:      # a damaged archive, or a foreign one
            raise _ModelFileError(f"{path}: not a readable model file (a damaged or truncated "
                                  f"archive: {_brief(exc)})") from exc
    _check_structure(pipeline, len(header["feature_columns"]), path)
    return SavedModel(pipeline, list(header["feature_columns"]), list(header["class_names"]),
                      list(header["neighbourhoods"]), list(header["features"]),
                      dict(header.get("metadata") or {}), header.get("pcss_version"))


def _brief(exc: BaseException) -> str:
    detail = str(exc)
    return f"{type(exc).__name__}: " + detail[:120] + ("..." if len(detail) > 120 else "")


def _not_an_archive(path, head: bytes) -> str:
    if head[:1] in (b"\x80", b"\x78"):         # a pickle, raw or zlib-compressed (joblib compress=3)
        return (f"{path}: not a readable model file: a pickle (joblib, as format 1 model files "
                f"were), not a pcss classic model file of format {FORMAT_VERSION} (a zip archive); "
                f"it was not unpickled, since unpickling can run any code: retrain the model with "
                f"this pcss (the workflow's train_evaluate_classic rules write {SUFFIX} files)")
    what = "a LAS/LAZ file" if head == b"LASF" else f"it starts with {head!r}"
    return f"{path}: not a readable model file: not a pcss classic model file ({what})"


def _read_header(zf: zipfile.ZipFile, path) -> dict[str, Any]:
    names = zf.namelist()
    twice = [n for n in (HEADER, PIPELINE) if names.count(n) > 1]
    if twice:   # zipfile reads the last of them, another tool the first: which is the model?
        raise _ModelFileError(f"{path}: not a readable model file (the archive holds {twice[0]} "
                              f"{names.count(twice[0])} times; a model file holds it once)")
    info = zf.getinfo(HEADER)                   # KeyError: not one of ours
    if info.file_size > _HEADER_LIMIT:
        raise _ModelFileError(f"{path}: not a readable model file ({HEADER} of {info.file_size} bytes)")
    header = parse_json(zf.read(info), f"{path}: not a readable model file ({HEADER})", error=_ModelFileError,
                        max_bytes=_HEADER_LIMIT)
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise _ModelFileError(f"{path}: not a readable model file: not a pcss classic model file "
                              f"(an archive whose {HEADER} names no format {FORMAT!r})")
    version = header.get("format_version")
    if not isinstance(version, int) or version < 2:
        raise _ModelFileError(f"{path}: not a readable model file (model format version {str(version)[:40]!r})")
    if version > FORMAT_VERSION:
        raise _ModelFileError(f"{path}: model format version {version} is newer than this pcss "
                              f"reads ({FORMAT_VERSION}): use a newer pcss, or retrain the model")
    try:
        validate_against(load_schema("classic_model"), header, f"its {HEADER}", strict=True)
    except ConfigError as exc:
        raise _ModelFileError(f"{path}: not a readable model file ({exc})") from None
    _check_header(header, path)
    return header


def _check_header(header: Mapping[str, Any], path) -> None:
    """What the schema cannot say: the neighbourhoods read, are bounded and give every column."""
    specs = []
    for text in header["neighbourhoods"]:
        try:
            specs.append(Neighbourhood.parse(text))
        except ValueError as exc:
            raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: neighbourhoods: {exc})") from None
        if (specs[-1].count or 0) > MAX_NEIGHBOURS or specs[-1].distance > MAX_DISTANCE:
            raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: neighbourhoods: {text!r} is "
                                  f"beyond what a model may ask: at most {MAX_NEIGHBOURS} neighbours and "
                                  f"{MAX_DISTANCE:g} m)")
    scales = {scale for spec in specs for scale in spec.scales}
    missing = [c for c in header["feature_columns"] if split_column(c)[1] not in (None, *scales)]
    if missing:
        raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: feature_columns {missing[:5]} are not "
                              f"given by its neighbourhoods {list(header['neighbourhoods'])} (scales "
                              f"{sorted(scales)}))")
    _check_features(header, specs, path)
    codes = (header.get("metadata") or {}).get("las_codes")
    if codes is not None and len(codes) != len(header["class_names"]):
        raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: metadata/las_codes has "
                              f"{len(codes)} codes for the {len(header['class_names'])} class_names)")


def _check_features(header: Mapping[str, Any], specs: Sequence[Neighbourhood], path) -> None:
    """The features are the registry's, and the feature columns are among the columns that
    ``pcss predict`` computes from them at the neighbourhoods (``spec_columns``): a column it
    does not compute would fail there, after the cloud's features were computed."""
    from pcss.features.columns import spec_columns
    from pcss.features.registry import BY_NAME, resolve

    try:
        features = resolve(header["features"])
    except ValueError as exc:
        raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: features: {exc})") from None
    given = {n for spec in specs for n in spec_columns(spec, features)} if specs else \
        {n for n in features if BY_NAME[n].kind == "point"}
    missing = [c for c in header["feature_columns"] if c not in given]
    if missing:
        raise _ModelFileError(f"{path}: not a readable model file ({HEADER}: feature_columns {missing[:5]} are not "
                              f"among the columns of its features {features[:8]} at its neighbourhoods "
                              f"{list(header['neighbourhoods'])})")


class _TrustedUnpickler(pickle.Unpickler):
    """Resolves only the names of ``TRUSTED`` (some through the narrow versions below)."""

    def find_class(self, module: str, name: str):
        if not _trusted(module, name):
            raise _Refused(f"{module}.{name}")
        import importlib

        found = getattr(importlib.import_module(module), name)
        if name == "newObj":
            return _new_object
        return {"__randomstate_ctor": _random_state, "__bit_generator_ctor": _bit_generator,
                "Tree": _tree}.get(name, found)


def _unpickle(stream, path):
    try:
        return _TrustedUnpickler(stream, fix_imports=False).load()
    except _Refused as exc:
        raise _ModelFileError(f"{path}: not a readable model file: its pipeline names {exc.name}, "
                              f"which is not among the types a pcss classic model holds "
                              f"(pcss.classic.model_io.TRUSTED); refused, nothing of it was run") from exc
    except (zipfile.BadZipFile, EOFError) as exc:
        raise _ModelFileError(f"{path}: not a readable model file (a damaged or truncated "
                              f"archive: {_brief(exc)})") from exc
    except Exception as exc:                 # whatever a damaged pickle makes the constructors raise
        raise _ModelFileError(f"{path}: not a readable model file (a damaged pipeline: "
                              f"{_brief(exc)})") from exc


def _named(cls, pairs) -> bool:
    import sys

    return isinstance(cls, type) and (cls.__module__, cls.__name__) in pairs \
        and getattr(sys.modules.get(cls.__module__), cls.__name__, None) is cls


def _new_object(cls):
    """``newObj`` of scikit-learn's binary trees and metrics, for those five classes only."""
    if not _named(cls, _NEW_OBJECT):
        raise pickle.UnpicklingError(f"newObj of {cls!r} refused")
    return cls.__new__(cls)


def _bit_generator(cls):
    from numpy.random import MT19937

    if cls is not MT19937:
        raise pickle.UnpicklingError(f"bit generator {cls!r} refused (MT19937 only)")
    return MT19937()


def _random_state(bit_generator, *_):
    from numpy.random import MT19937, RandomState

    if type(bit_generator) is not MT19937:
        raise pickle.UnpicklingError(f"random state of {type(bit_generator).__name__} refused")
    return RandomState(bit_generator)


def _tree(n_features, n_classes, n_outputs):
    """``Tree(n_features, n_classes, n_outputs)`` once the compiled constructor cannot read
    past ``n_classes``."""
    import numpy as np
    from sklearn.tree._tree import Tree

    ints = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (n_features, n_outputs))
    if not (ints and n_features > 0 and n_outputs > 0 and isinstance(n_classes, np.ndarray)
            and n_classes.ndim == 1 and n_classes.dtype.kind in "iu" and n_classes.shape[0] == n_outputs
            and (n_classes > 0).all()):
        raise pickle.UnpicklingError("inconsistent Tree arguments")
    return Tree(int(n_features), n_classes.astype(np.intp), int(n_outputs))


def _objects(root):
    """Every object reachable from ``root`` through containers and instance attributes."""
    import numpy as np

    seen, todo = set(), [root]
    while todo:
        obj = todo.pop()
        if id(obj) in seen or isinstance(obj, (str, bytes, bytearray, int, float, type(None))):
            continue
        seen.add(id(obj))
        yield obj
        if isinstance(obj, dict):
            todo.extend(obj.values())
        elif isinstance(obj, (list, tuple, set, frozenset)):
            todo.extend(obj)
        elif isinstance(obj, np.ndarray):
            if obj.dtype.hasobject:
                todo.extend(obj.ravel().tolist())
        elif hasattr(obj, "__dict__") and not isinstance(obj, type):
            todo.extend(vars(obj).values())


def _check_structure(pipeline, width: int, path) -> None:
    """ValueError naming the file unless the pipeline's compiled trees and widths are sound."""
    from sklearn.pipeline import Pipeline

    if type(pipeline) is not Pipeline:
        raise _ModelFileError(f"{path}: not a readable model file (its pipeline is a "
                              f"{type(pipeline).__name__}, not a scikit-learn Pipeline)")
    import sys

    tree_types = tuple(getattr(sys.modules.get(m), n) for m, n in
                       (("sklearn.tree._tree", "Tree"), *sorted(_NEW_OBJECT))
                       if hasattr(sys.modules.get(m), n))   # only what unpickling imported
    try:
        for obj in _objects(pipeline):
            n_in = getattr(obj, "n_features_in_", width) if hasattr(obj, "get_params") else width
            if n_in != width:
                raise ValueError(f"{type(obj).__name__} takes {n_in} features, the model {width}")
            if isinstance(obj, tree_types):
                _check_compiled(obj, width)
    except _ModelFileError:
        raise
    except Exception as exc:
        raise _ModelFileError(f"{path}: not a readable model file (a damaged pipeline: "
                              f"{_brief(exc)})") from exc


def _check_compiled(obj, width: int) -> None:
    import numpy as np

    name = type(obj).__name__
    if name == "Tree":
        n = obj.node_count
        if not (0 < n <= obj.capacity) or obj.n_features != width:
            raise ValueError(f"a decision tree of {n} nodes (capacity {obj.capacity}) on "
                             f"{obj.n_features} features")
        left, right, feature = obj.children_left, obj.children_right, obj.feature
        leaf = left == -1
        ids = np.arange(n)
        outside = (left <= ids) | (right <= ids) | (left >= n) | (right >= n) \
            | (feature < 0) | (feature >= width)
        bad = (leaf != (right == -1)) | (~leaf & outside)
        if bad.any():
            raise ValueError(f"decision tree node {int(np.flatnonzero(bad)[0])} points outside the tree")
    elif name in ("KDTree", "BallTree"):
        data, idx, nodes, bounds = (np.asarray(a) for a in obj.get_arrays())
        state = obj.__getstate__()
        n_levels, n_nodes, samples = state[5], state[6], data.shape[0]
        start, end, is_leaf = nodes["idx_start"], nodes["idx_end"], nodes["is_leaf"].astype(bool)
        inner = ~is_leaf & (2 * np.arange(n_nodes) + 2 >= n_nodes)
        ok = (data.ndim == 2 and data.shape[1] == width and idx.shape == (samples,)
              and ((idx >= 0) & (idx < samples)).all() and n_nodes == nodes.shape[0] >= 1
              and n_nodes == 2 ** n_levels - 1 and ((start >= 0) & (start <= end) & (end <= samples)).all()
              and not inner.any()
              and bounds.shape == ((2 if name == "KDTree" else 1), n_nodes, width))
        if not ok:
            raise ValueError(f"a {name} whose index arrays point outside its data")
    else:                                   # a distance metric: only Minkowski reads its weights
        vec = np.asarray(obj.__getstate__()[1])
        if name == "MinkowskiDistance64" and vec.shape[0] not in (0, width):
            raise ValueError(f"Minkowski weights of {vec.shape[0]} for {width} features")
