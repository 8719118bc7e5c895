"""Start-up of the command line: `pcss --version` and a subcommand's --help load no array,
numba, scientific or plotting library (each subcommand imports its own when it runs)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numpy", "pyarrow", "pandas", "numba", "scipy", "sklearn", "matplotlib", "laspy",
         "pcss.features", "pcss.selection", "pcss.classic")


def _modules_after(args: list[str], tmp_path) -> set[str]:
    """Top-level names of the modules a fresh interpreter holds after ``pcss ARGS`` (main()
    reading the process's command line, as the console script does)."""
    listing = tmp_path / "modules.json"
    code = ("import json, sys\n"
            "from pcss.cli import main\n"
            f"sys.argv = ['pcss', *{args!r}]\n"
            "try:\n"
            "    main()\n"
            "except SystemExit:\n"
            "    pass\n"
            f"open({str(listing)!r}, 'w').write(json.dumps(sorted(sys.modules)))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(listing.read_text()))


def _loaded(modules: set[str], names) -> list[str]:
    return [n for n in names if any(m == n or m.startswith(n + ".") for m in modules)]


@pytest.mark.parametrize("args", [["--version"], ["--help"], ["features", "--help"],
                                  ["info", "--help"], ["convert", "--help"]])
def test_no_heavy_module_before_a_command_runs(args, tmp_path):
    assert _loaded(_modules_after(args, tmp_path), HEAVY) == []


def test_features_help_still_lists_its_options(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "pcss.cli", "features", "--help"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for option in ("--radii", "--knn", "--min-count", "--max-dist", "--features", "--unit",
                   "--format", "--threads"):
        assert option in proc.stdout


def test_the_command_list_names_every_command():
    proc = subprocess.run([sys.executable, "-m", "pcss.cli", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    for command in ("info", "convert", "features", "rank", "predict"):
        assert command in proc.stdout


def test_a_features_run_loads_no_scorer_model_or_plotting_library(tmp_path):
    """`pcss features` needs numpy, pyarrow and numba, not the ranking, the classifiers,
    scikit-learn or matplotlib. (pandas and scipy are still loaded here: by pyarrow's Parquet
    reader and by numba's own initialisation.)"""
    import numpy as np

    from pcss import io

    rng = np.random.default_rng(0)
    src = tmp_path / "cloud.parquet"
    io.write(io.make_table({c: rng.random(300) for c in "xyz"}), src)
    out = tmp_path / "features.parquet"
    modules = _modules_after(["features", str(src), str(out), "--radii", "0.5",
                              "--features", "planarity"], tmp_path)
    assert out.is_file()
    assert _loaded(modules, ("sklearn", "matplotlib", "pcss.selection", "pcss.classic")) == []


def test_a_features_run_from_las_loads_no_pandas_scipy_linalg_or_requests(tmp_path):
    """LAS in, Parquet out: pcss builds its Arrow arrays from numpy and reads them back without
    pyarrow's pandas shim (``pa.array``, ``to_numpy``, ``pa.table`` import pandas on first use,
    0.23 s); numba's initialisation does not import scipy.linalg for its BLAS check (0.14-0.22
    s), nor laspy requests (0.06 s). A Parquet input still loads pandas (``pq.read_table``
    imports pyarrow.dataset)."""
    import numpy as np

    from pcss import io

    rng = np.random.default_rng(0)
    src = tmp_path / "cloud.las"
    io.write(io.make_table({**{c: rng.random(300) for c in "xyz"},
                            "intensity": rng.integers(0, 100, 300)}), src)
    out = tmp_path / "features.parquet"
    modules = _modules_after(["features", str(src), str(out), "--radii", "0.5",
                              "--features", "planarity", "intensity"], tmp_path)
    assert out.is_file()
    assert _loaded(modules, ("pandas", "scipy.linalg", "requests")) == []


def test_features_settings_are_for_its_own_process_only(tmp_path, monkeypatch):
    """`pcss features` as a process collects garbage rarely (numba's 120,000 long-lived objects
    were scanned 273 times: 0.1 s), freezes what it holds before the interpreter's teardown
    (whose collections would scan it all: 0.2 s), lets OpenMP threads wait passively and numpy's
    BLAS start no threads unless told otherwise; main() called in a process leaves all four."""
    import gc
    import os

    import numpy as np

    from pcss import io
    from pcss.cli import main

    src, out = tmp_path / "cloud.las", tmp_path / "features.parquet"
    io.write(io.make_table({c: np.random.default_rng(0).random(200) for c in "xyz"}), src)
    args = ["features", str(src), str(out), "--radii", "0.5", "--features", "planarity"]
    code = ("import gc, sys\nfrom pcss.cli import main\n"
            f"sys.argv = ['pcss', *{args!r}]\n"
            "assert main() == 0\nimport os\n"
            "print(gc.get_freeze_count(), gc.get_threshold()[0], os.environ.get('OMP_WAIT_POLICY'),\n"
            "      os.environ.get('OPENBLAS_NUM_THREADS'))\n")
    settings = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "OPENBLAS_NUM_THREADS")
    env = {k: v for k, v in os.environ.items() if k not in settings}
    for given, expected in (({}, ["PASSIVE", "1"]), ({"OMP_WAIT_POLICY": "ACTIVE", "OPENBLAS_NUM_THREADS": "4"},
                                                    ["ACTIVE", "4"])):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**env, **given})
        assert proc.returncode == 0, proc.stderr
        frozen, threshold, *values = proc.stdout.split()[-4:]
        assert int(frozen) > 0 and int(threshold) > 700 and values == expected
    for name in settings:
        monkeypatch.delenv(name, raising=False)
    before = gc.get_freeze_count(), gc.get_threshold()
    assert main(args) == 0 and (gc.get_freeze_count(), gc.get_threshold()) == before
    assert not set(settings) & set(os.environ)


def test_the_full_parser_is_still_available():
    """build_parser() without arguments builds every sub-parser, as before."""
    from pcss.cli import build_parser

    args = build_parser().parse_args(["rank", "t.parquet", "--label", "class", "--out", "s.json"])
    assert args.command == "rank" and args.label == "class" and callable(args.run)


# --- a full disk: `pcss: error: <file>: ...`, exit 2, no partial file ------------------------

@pytest.fixture()
def tiny_disk(tmp_path):
    """A real 64 KiB tmpfs (needs root and permission to mount; skipped otherwise)."""
    import os

    folder = tmp_path / "tiny"
    folder.mkdir()
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        pytest.skip("filling a disk needs a small filesystem: mounting a tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a 64k tmpfs here: {mounted.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False)


@pytest.fixture()
def big_cloud(tmp_path):
    """20,000 random points (about 500 KB in any format: far more than the tiny disk holds)."""
    import numpy as np

    from pcss import io

    rng = np.random.default_rng(3)
    n = 20_000
    table = io.make_table({"x": rng.random(n) * 50, "y": rng.random(n) * 50, "z": rng.random(n) * 5,
                           "intensity": rng.integers(0, 65535, n).astype(np.uint16)})
    path = tmp_path / "big.parquet"
    io.write(table, path)
    return path


def _fails_naming(out, capsys, args) -> str:
    from pcss.cli import main

    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcss: error: {out}: "), err
    assert "Traceback" not in err
    assert list(out.parent.iterdir()) == []   # neither the file nor its temporary
    return err


@pytest.mark.parametrize("name", ["out.parquet", "out.las", "out.laz", "out.ply"])
def test_convert_onto_a_full_disk(big_cloud, tiny_disk, capsys, name):
    out = tiny_disk / name
    err = _fails_naming(out, capsys, ["convert", str(big_cloud), str(out)])
    assert "No space left on device" in err or "the disk is full" in err, err


@pytest.mark.parametrize("name", ["features.parquet", "features.laz", "features.ply"])
def test_features_onto_a_full_disk(big_cloud, tiny_disk, capsys, name):
    out = tiny_disk / name
    err = _fails_naming(out, capsys, ["features", str(big_cloud), str(out), "--radii", "2",
                                      "--features", "planarity", "linearity"])
    assert "No space left on device" in err or "the disk is full" in err, err


def test_laz_onto_a_full_disk_with_the_single_threaded_lazrs_backend(big_cloud, tiny_disk, capsys,
                                                                     monkeypatch):
    """lazrs's serial backend reports a failed write as its own lazrs.LazrsError (a
    RuntimeError, not an OSError): the same one-line error."""
    laspy = pytest.importorskip("laspy")
    pytest.importorskip("lazrs")
    write = laspy.LasData.write

    def serial(self, destination, do_compress=None, laz_backend=None):
        return write(self, destination, do_compress=do_compress, laz_backend=laspy.LazBackend.Lazrs)

    monkeypatch.setattr(laspy.LasData, "write", serial)
    out = tiny_disk / "out.laz"
    err = _fails_naming(out, capsys, ["convert", str(big_cloud), str(out)])
    assert "cannot write LAS" in err and "the disk is full" in err, err
