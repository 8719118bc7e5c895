"""`pcss features IN OUT`: per-point geometric features of any readable cloud.

The sub-parser is defined in ``pcss.cli`` (importing this module loads numba and the kernels);
this module runs the command.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from pcss import io
from pcss.errors import CloudFormatError, ConfigError
from pcss.features.compute import column_names, compute_features, feature_batches
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.registry import resolve
from pcss.io.atomic import refuse_overwriting_inputs
from pcss.io.inputs import unique
from pcss.io.canonical import arrow_array, coordinates, numpy_values
from pcss.io.units import UNITS_TO_METRES


def specs_from_args(args: argparse.Namespace) -> list[Neighbourhood]:
    """The neighbourhoods the options ask for; ConfigError naming the option otherwise."""
    specs = []
    if args.radii:
        specs.append(_spec("--radii", Neighbourhood.radius, *args.radii))
    for option, count, make in (("--knn", args.knn, Neighbourhood.knn),
                                ("--min-count", args.min_count, Neighbourhood.min_count)):
        if count is not None:
            if args.max_dist is None:
                raise ConfigError("--knn and --min-count need --max-dist")
            specs.append(_spec(f"{option} / --max-dist", make, count, args.max_dist))
    if not specs:
        raise ConfigError("give --radii, or --knn/--min-count with --max-dist")
    return specs


def _spec(option: str, make, *values) -> Neighbourhood:
    try:
        return make(*values)
    except ValueError as exc:
        raise ConfigError(f"{option}: {exc}") from None


def run_features(args: argparse.Namespace) -> None:
    refuse_overwriting_inputs(args.output, args.input)
    specs = specs_from_args(args)
    try:
        names = resolve(unique("--features", args.features) if args.features else args.features)
    except ValueError as exc:
        raise ConfigError(f"--features: {exc}") from None
    parquet = _writes_parquet(args.output)
    if parquet:   # a feature table: the coordinates alone, no table of the cloud (io.read_xyz)
        xyz, intensity, meta = io.read_xyz(args.input, args.format, intensity="intensity" in names)
    else:         # the cloud plus the features
        cloud = io.read(args.input, args.format)
        xyz, intensity, meta = coordinates(cloud, intensity=True)
    if len(xyz) == 0:   # no neighbourhood to compute, no table to write
        raise CloudFormatError(args.input, "the cloud has no points")
    if "intensity" in names and intensity is None:
        raise ConfigError(f"--features intensity: {args.input} has no intensity field")
    scale = UNITS_TO_METRES[args.unit]
    if scale != 1.0:   # x * 1.0 is x: no copy of the coordinates for metres
        xyz = xyz * scale
    offset = np.asarray(meta.get("offset") or [0.0, 0.0, 0.0], np.float64) * scale
    ground = _ground(xyz + offset) if "height_above_ground" in names else None
    inputs = dict(threads=args.threads, intensity=intensity, offset=offset, ground=ground)
    if parquet:   # written batch by batch: one batch of the table is held, not all of it
        from pcss.io.parquet import write_feature_batches

        meta = {"source": str(args.input), "neighbourhoods": [str(s) for s in specs], "features": names}
        with _bar(len(xyz) * len(specs), "features " + " ".join(map(str, specs))) as bar:
            batches = feature_batches(xyz, specs, names, **inputs, progress=bar.update)
            write_feature_batches(batches, args.output, meta, len(xyz))
        ncolumns = len(dict.fromkeys(c for spec in specs for c in column_names(spec, names)))
    else:
        columns: dict = {}
        for spec in specs:
            with _bar(len(xyz), f"features {spec}") as bar:
                columns.update(compute_features(xyz, spec, names, **inputs, progress=bar.update))
        for name, values in columns.items():
            cloud = cloud.append_column(name, arrow_array(values))
        io.write(cloud, args.output, **_las_options(cloud, args.output))
        ncolumns = len(columns)
    print(f"{args.output}: {len(xyz)} points, {ncolumns} feature columns")


def prepare_process(args: argparse.Namespace) -> None:
    """What a ``pcss features`` process sets for itself before it runs (``pcss.cli.main`` calls
    this for the process's own command line only; measured in fresh processes):

    - OpenMP threads wait passively (``OMP_WAIT_POLICY=PASSIVE``, unless OMP_WAIT_POLICY or
      GOMP_SPINCOUNT is set): numba's threads otherwise spin at each parallel loop's end and
      between loops (GNU OpenMP: up to 300,000 spins), 0.3-0.4 s of CPU in a run, taken from
      the thread with work wherever another job holds a core (6 alternating runs with one
      core taken: 3.50 -> 3.06 s; 20 small computations between sleeps: CPU 1.0 -> 0.05 s);
    - numba's first compile or cache load imports ``numba.np.arraymath``, which imports
      scipy.linalg only to learn whether BLAS is there (for np.correlate / np.convolve): 0.14-0.22
      s, a third of the kernels' first call; the kernels use no BLAS, so the check fails here;
    - laspy (for a LAS/LAZ input) imports requests, 0.06 s, to read COPC files over HTTP.

    Both modules stay importable afterwards. Not done in the library: another OpenMP, numba or
    laspy user of the same process would lose its spinning, BLAS or HTTP there.
    """
    if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
        os.environ["OMP_WAIT_POLICY"] = "PASSIVE"   # read when numba first loads OpenMP
    _import_without("numba.np.arraymath", "scipy.linalg.cython_blas")
    try:
        las = (args.format or io.infer_format(args.input)) == "las"
    except CloudFormatError:   # reported where it was, by the read
        las = False
    if las:
        _import_without("laspy", "requests")


def _import_without(module: str, absent: str) -> None:
    """Import ``module`` while ``absent`` cannot be imported (its import raises ImportError)."""
    if module in sys.modules or absent in sys.modules:
        return
    sys.modules[absent] = None
    try:
        importlib.import_module(module)
    except ImportError:   # not installed: the command says so where it needs it
        pass
    finally:
        del sys.modules[absent]


def _bar(total: int, desc: str) -> tqdm:
    """A progress bar, on a terminal only (disable=None)."""
    return tqdm(total=total, desc=desc, unit=" points", unit_scale=True, mininterval=2, disable=None)


def _writes_parquet(output: str) -> bool:
    """Whether the output is a feature table; an output whose format cannot be told fails
    where it did, at the write (after the input's own errors)."""
    try:
        return io.infer_format(output) == "parquet"
    except CloudFormatError:
        return False


def _ground(xyz: np.ndarray):
    """The cloud's own ground model, for height_above_ground (default settings)."""
    from pcss.features.ground import fit_ground

    return fit_ground(xyz)


def _las_options(cloud: pa.Table, output: str) -> dict:
    """Native labels that LAS cannot hold as a classification (Oakland's 1001..1500) stay extra bytes."""
    if io.infer_format(output) != "las" or "label" not in cloud.column_names or "class" in cloud.column_names:
        return {}
    labels = numpy_values(cloud.column("label"))
    fits = labels.size == 0 or (labels.min() >= 0 and labels.max() <= 255)
    return {} if fits else {"classification": None}
