"""The import direction between the units of pcss (a unit is the first name under pcss: classic, io, ...)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path
from typing import NamedTuple

import pytest

# One direction: errors/schema -> io -> datasets, features, results -> train -> stages (selection, classic,
# range, points; none sees another) -> report -> cli/workflow. The report reads result documents only, so it
# sees no stage. The root `pcss` (for __version__) may be imported by anyone and imports nothing.
# A new unit has to be placed here deliberately. `lazy` (a package's names imported on first use)
# imports nothing and sits below everything.
ANYTHING = "*"
_LOWER = {"errors", "schema", "io", "datasets", "features", "results", "train"}
ALLOWED: dict[str, set[str] | str] = {
    "errors": set(),
    "lazy": set(),
    "schema": {"errors"},
    "io": {"errors", "schema"},
    "datasets": {"errors", "schema", "io"},
    "features": {"errors", "schema", "io", "lazy"},
    "results": {"errors", "schema", "io"},
    "train": {"errors", "schema", "io", "datasets", "features", "results", "lazy"},
    "selection": _LOWER,
    "classic": _LOWER,
    "range": _LOWER,
    "points": _LOWER,
    "report": {"errors", "schema", "io", "results"},
    "cli": ANYTHING,
    "workflow": ANYTHING,
}

PACKAGE = "pcss"
SRC = Path(__file__).resolve().parents[1] / "src" / PACKAGE


class Edge(NamedTuple):
    module: str
    line: int
    target: str


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Every module of the package, by dotted name (a package by its __init__.py)."""
    names = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join((package, *parts))] = path
    return names


def scan(root: Path, package: str) -> list[Edge]:
    """Every import of a `package...` module anywhere in the tree (top level, in functions, relative)."""
    modules = module_names(root, package)
    edges = []
    for module, path in modules.items():
        here = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join([*here[: len(here) - node.level + 1], *([base] if base else [])])
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            ours = [t for t in dict.fromkeys(targets) if t == package or t.startswith(package + ".")]
            edges += [Edge(module, node.lineno, t) for t in ours]
    return sorted(edges)


def unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def allowed(src: str, dst: str) -> bool:
    return src == dst or dst == PACKAGE or ALLOWED[src] == ANYTHING or dst in ALLOWED[src]


def grouped(edges: list[Edge]) -> str:
    groups = defaultdict(list)
    for e in edges:
        groups[unit(e.module), unit(e.target)].append(e)
    return "\n".join(
        f"{src} -> {dst}:\n" + "\n".join(f"  {e.module} (line {e.line}) -> {e.target}" for e in group)
        for (src, dst), group in sorted(groups.items())
    )


def unit_cycles(edges: list[Edge]) -> list[list[str]]:
    """The strongly connected components of more than one unit."""
    graph = defaultdict(set)
    for e in edges:
        if unit(e.module) != unit(e.target):
            graph[unit(e.module)].add(unit(e.target))

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for nxt in graph[todo.pop()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        return seen

    reachable = {u: reach(u) for u in list(graph)}
    components = {frozenset({u} | {v for v in reachable[u] if u in reachable.get(v, ())}) for u in reachable}
    return sorted(sorted(c) for c in components if len(c) > 1)


@pytest.fixture(scope="module")
def edges() -> list[Edge]:
    return scan(SRC, PACKAGE)


def test_scanner_sees_the_real_tree(edges):
    assert len(edges) > 50, f"only {len(edges)} pcss imports found under {SRC}: is the scanner broken?"


def test_every_unit_is_placed_in_the_table():
    units = {unit(m) for m in module_names(SRC, PACKAGE)} - {PACKAGE}
    missing = sorted(units - ALLOWED.keys())
    if missing:
        pytest.fail(f"units not in ALLOWED (place them in the layering on purpose): {missing}", pytrace=False)


def test_no_import_goes_against_the_table(edges):
    bad = [e for e in edges if unit(e.module) in ALLOWED and not allowed(unit(e.module), unit(e.target))]
    if bad:
        pytest.fail(f"{len(bad)} imports go against the layering in ALLOWED:\n{grouped(bad)}", pytrace=False)


def test_no_cycle_between_units(edges):
    cycles = unit_cycles(edges)
    if cycles:
        pairs = [{unit(e.module), unit(e.target)} for e in edges]
        inside = [e for e, p in zip(edges, pairs) if len(p) == 2 and any(p <= set(c) for c in cycles)]
        pytest.fail(f"import cycles between units: {cycles}, through:\n{grouped(inside)}", pytrace=False)


def test_root_imports_nothing_from_the_package(edges):
    bad = [e for e in edges if e.module == PACKAGE]
    if bad:
        pytest.fail(f"{PACKAGE}/__init__.py must import nothing from {PACKAGE}:\n{grouped(bad)}", False)


def test_scanner_on_a_synthetic_tree(tmp_path):
    files = {
        "__init__.py": "import fakery\n",
        "errors.py": "",
        "io/__init__.py": "from . import las\n",
        "io/las.py": "import os\n\ndef read():\n    from fake.errors import E\n    import fake.io.ply\n",
        "io/ply.py": "",
        "report/tables.py": "from ..io.las import read\nfrom fake import io, __version__\n",
        "cli.py": "from fake.io import ply, las as l\nimport fake\n",
        "data/datasets/a.yaml": "name: a\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)

    found = set(scan(tmp_path, "fake"))

    assert found == {
        Edge("fake.io", 1, "fake.io.las"),
        Edge("fake.io.las", 4, "fake.errors"),
        Edge("fake.io.las", 5, "fake.io.ply"),
        Edge("fake.report.tables", 1, "fake.io.las"),
        Edge("fake.report.tables", 2, "fake.io"),
        Edge("fake.report.tables", 2, "fake"),
        Edge("fake.cli", 1, "fake.io.ply"),
        Edge("fake.cli", 1, "fake.io.las"),
        Edge("fake.cli", 2, "fake"),
    }
    assert {unit(e.target) for e in found} == {"fake", "errors", "io"}
    assert unit_cycles([Edge("fake.a.x", 1, "fake.b"), Edge("fake.b.y", 1, "fake.a"), *found]) == [["a", "b"]]
