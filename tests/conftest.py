"""Shared fixtures: where the real sample data lives (../shared/data, or $PCSS_SHARED_DATA)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    return Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data")).resolve()


# Under pytest-xdist each worker shares the cores with the others: its OpenMP / torch threads
# default to its share (unless OMP_NUM_THREADS says otherwise), so that the workers' thread pools
# do not spin against each other (set before any test imports torch or numpy's BLAS).
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
if _WORKERS > 1 and "OMP_NUM_THREADS" not in os.environ:
    os.environ["OMP_NUM_THREADS"] = str(max(1, (os.cpu_count() or 1) // _WORKERS))

# The library's own default for the samples is inside the working directory; where the team's
# folder is beside the checkout, the tests (and the workflows they start) read it from there.
if (shared_data_dir() / "README.md").is_file():
    os.environ.setdefault("PCSS_SHARED_DATA", str(shared_data_dir()))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real labelled samples; tests that need it skip with the reason when absent."""
    root = shared_data_dir()
    if not (root / "README.md").is_file():
        pytest.skip(f"real sample data not found at {root} (set PCSS_SHARED_DATA to its folder)")
    return root


@pytest.fixture()
def one_torch_thread():
    """One torch thread for tests of tiny tensors: threads gain nothing there, and on a busy
    2-core machine OpenMP's barriers can make a 2-thread run ten times slower. The number of
    threads before the test comes back after it."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture()
def no_hang():
    """Fail, rather than hang, a test whose command waits on a named pipe (60 s)."""
    import signal

    def stop(*_):
        raise TimeoutError("the command waited on a named pipe")

    before = signal.signal(signal.SIGALRM, stop)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, before)


class SidecarEdits:
    """Copies of a torch model (``MODEL.safetensors`` + ``MODEL.json``) with an edited sidecar,
    and seeded random edits of it, for the tests that a bad sidecar is refused naming the file
    and the key (tests/points, tests/range: test_untrusted_sidecars.py)."""

    NESTED = "@@NESTED@@"
    BAD_VALUES = ["x", True, None, [], {}, 0, -1, 10**12, 1e300, -1e300, 2.5, [[["deep"]]]]

    def __init__(self, folder: Path):
        self.folder = folder

    def copy(self, model: Path, text: str) -> Path:
        """The model's weights beside a sidecar of the given text."""
        import shutil

        path = self.folder / "edited.safetensors"
        shutil.copy(model, path)
        path.with_suffix(".json").write_text(text)
        return path

    def edited(self, model: Path, change) -> Path:
        """The model with ``change(sidecar)`` applied to its sidecar (in place, a dict)."""
        import json

        side = json.loads(model.with_suffix(".json").read_text())
        change(side)
        return self.copy(model, json.dumps(side))

    def refused(self, load, path: Path, *words: str) -> str:
        """``load(path)``'s ModelFileError message, which names the file and each of ``words``."""
        from pcss.train import ModelFileError

        with pytest.raises(ModelFileError) as caught:
            load(path)
        message = str(caught.value)
        assert str(path.with_suffix("")) in message, message
        for word in words:
            assert word in message, message
        return message

    def mutated(self, side: dict, rng) -> tuple[str, str]:
        """One random edit of ``side`` (wrong type, huge / zero / negative number, unknown,
        missing or deeply nested key): (the JSON text, the key a refusal must name). An optional
        architecture key left out names the architecture: the weights do not fit it."""
        import json

        objects = [(p, v) for p, v in _places(side) if isinstance(v, dict)]
        how = rng.choice(["value", "value", "unknown", "missing", "nested"])
        if how == "unknown":
            rng.choice(objects)[1]["zz_unknown"] = rng.choice(self.BAD_VALUES[:6])
            return json.dumps(side), "zz_unknown"
        if how == "missing":
            path, obj = rng.choice([(p, o) for p, o in objects if o])
            key = rng.choice(sorted(obj))
            del obj[key]
            return json.dumps(side), "architecture" if path[:1] == ("architecture",) else str(key)
        path, _ = rng.choice([(p, v) for p, v in _places(side) if p])
        parent = side
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = self.NESTED if how == "nested" else rng.choice(self.BAD_VALUES)
        depth = rng.choice([5, 40, 3000])
        return (json.dumps(side).replace(f'"{self.NESTED}"', "[" * depth + "]" * depth),
                str(next(k for k in reversed(path) if isinstance(k, str))))

    def fuzz(self, load, model: Path, *, seed: int, trials: int, usable) -> int:
        """``trials`` random edits of the model's sidecar: each loads (and ``usable(network,
        sidecar)`` holds) or is a ModelFileError naming the file and the key, within 10 s;
        returns how many were refused."""
        import json
        import random
        import time

        from pcss.train import ModelFileError

        rng = random.Random(seed)
        good = model.with_suffix(".json").read_text()
        refused = 0
        for trial in range(trials):
            text, key = self.mutated(json.loads(good), rng)
            path = self.copy(model, text)
            start = time.perf_counter()
            try:
                network, sidecar = load(path)
            except ModelFileError as exc:
                refused += 1
                named = key in str(exc) or (key == "architecture" and "do not fit the architecture" in str(exc))
                assert named and str(path.with_suffix("")) in str(exc), (trial, key, str(exc)[:500])
            else:
                assert usable(network, sidecar), (trial, key)
            assert time.perf_counter() - start < 10, (trial, key)
        return refused


def _places(node, path=()):
    """Every (path, value) of a JSON document, containers included."""
    yield path, node
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield from _places(value, (*path, key))


@pytest.fixture()
def sidecar_edits(tmp_path) -> SidecarEdits:
    return SidecarEdits(tmp_path)


# The files that run a whole workflow, longest first: scheduled before the rest, so that under
# pytest-xdist (one file per worker at a time) the demo's run overlaps the short tests instead of
# starting after them. The order inside a file is kept.
_FIRST = ("workflow/test_demo.py", "workflow/test_classic_workflow.py", "workflow/test_own_data.py",
          "range/test_real_frames.py", "workflow/test_ranking_workflow.py")


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        path = item.nodeid.split("::")[0]
        return next((i for i, name in enumerate(_FIRST) if path.endswith(name)), len(_FIRST))

    items.sort(key=rank)
