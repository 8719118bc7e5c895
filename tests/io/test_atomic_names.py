"""Temporary files of atomic writes (issue 24): their names fit the file system's 255 bytes for
any legal output name, and the one a killed write left behind is cleaned by the next write of
the same output, never one that a live process is writing, nor one of another output."""

from __future__ import annotations

import errno
import json
import random
import subprocess
import sys
import textwrap
import types

import numpy as np
import pytest

from pcss import io
from pcss.io.atomic import NAME_MAX, atomic_path, temporary_name, write_json


def tiny_table():
    return io.make_table({"x": np.arange(5.0), "y": np.arange(5.0), "z": np.zeros(5)})


@pytest.mark.parametrize("name", ["a" * 244 + ".parquet", "é" * 122 + ".laz", "b" * 251 + ".las",
                                  "c." + "d" * 253, "e" * 255])
def test_an_output_name_of_up_to_255_bytes_is_written(tmp_path, name):
    target = tmp_path / name
    assert len(name.encode()) <= NAME_MAX
    if name.endswith((".parquet", ".laz", ".las")):
        io.write(tiny_table(), target)
        assert io.read(target).num_rows == 5
    else:
        write_json(target, {"a": 1})
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_temporary_names_fit_and_tell_outputs_apart():
    rng = random.Random(24)
    alphabet = "abcé€😀._-"
    names = set()
    for _ in range(300):
        stem = "".join(rng.choice(alphabet) for _ in range(rng.randrange(1, 90)))
        name = stem + rng.choice(["", ".las", ".parquet", ".tar.gz", "." + "s" * 40])
        while len(name.encode()) > NAME_MAX:
            name = name[1:]
        for tag in ("0", "7", "abcdefgh"):
            temp = temporary_name(name, tag)
            assert len(temp.encode()) <= NAME_MAX and temp.startswith(".") and "/" not in temp
        names.add((name, temporary_name(name, "0")))
    assert len({temp for _, temp in names}) == len({name for name, _ in names})
    # two long names that share their first 240 bytes still get their own temporaries
    assert temporary_name("f" * 240 + "1.las", "0") != temporary_name("f" * 240 + "2.las", "0")


def _killed_write(target, size=1_000_000) -> None:
    """A process that dies by SIGKILL halfway through writing ``target``."""
    code = textwrap.dedent(f"""
        import os, signal
        from pcss.io.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            tmp.write_bytes(b"x" * {size})
            os.kill(os.getpid(), signal.SIGKILL)
    """)
    assert subprocess.run([sys.executable, "-c", code]).returncode == -9


@pytest.mark.parametrize("name", ["out.json", "g" * 250 + ".json"])
def test_the_next_write_removes_what_a_killed_write_left(tmp_path, name):
    target = tmp_path / name
    _killed_write(target)
    left = [p for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].name.startswith(".") and left[0].stat().st_size == 1_000_000
    write_json(target, {"done": True})
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_a_stale_temporary_in_a_later_slot_is_removed_too(tmp_path):
    target = tmp_path / "out.json"
    with atomic_path(target):   # slot 0 is busy while the killed write takes slot 1
        _killed_write(target)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) == 2 and left[0].startswith(".out.") and left[1] == "out.json"
    write_json(target, {"done": True})
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_a_live_writers_temporary_is_left_alone_a_dead_ones_removed(tmp_path):
    """Another process writes the output (slot 0) while a killed write's file lies in slot 1: our
    write takes slot 1 over; the live write goes on and finishes."""
    target = tmp_path / "out.json"
    code = textwrap.dedent(f"""
        import sys
        from pcss.io.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            tmp.write_text("from the other process")
            print("writing", flush=True)
            sys.stdin.readline()
    """)
    other = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline() == "writing\n"
        live = list(tmp_path.iterdir())
        _killed_write(target)
        write_json(target, {"mine": True})
        assert sorted(tmp_path.iterdir()) == sorted([*live, target])
        assert live[0].read_text() == "from the other process"
    finally:
        other.communicate("go\n", timeout=60)
    assert other.returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
    assert target.read_text() == "from the other process"


def test_temporaries_of_other_outputs_and_planted_links_are_left_alone(tmp_path):
    others = [tmp_path / temporary_name(name, "0") for name in ("out.b.json", "out.json.json", "xout.json")]
    others.append(tmp_path / ".out.k2j4x9q1.tmp.json")   # the earlier scheme: nothing says it is stale
    for path in others:
        path.write_text("left")
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (tmp_path / temporary_name("out.json", "0")).symlink_to(victim)   # never followed, never emptied
    write_json(tmp_path / "out.json", {"a": 1})
    assert all(p.read_text() == "left" for p in others) and victim.read_text() == "keep me"
    assert json.loads((tmp_path / "out.json").read_text()) == {"a": 1}


def test_without_locks_a_unique_name_is_used_and_nothing_is_left(tmp_path, monkeypatch):
    import fcntl

    from pcss.io import atomic

    def refuse(fd, operation):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(atomic, "fcntl", types.SimpleNamespace(LOCK_EX=fcntl.LOCK_EX, LOCK_NB=fcntl.LOCK_NB,
                                                                flock=refuse))
    target = tmp_path / "out.json"
    with atomic_path(target) as tmp:
        assert tmp.name.startswith(temporary_name(target, "")[:-len(".tmp.json")])
        assert len(tmp.name.encode()) <= NAME_MAX and [p.name for p in tmp_path.iterdir()] == [tmp.name]
        tmp.write_text("{}")
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]
