"""An output that is an input is refused before any work, whatever name it is given under
(the same path, a symlink, a hard link): the input's bytes stay as they were, exit 2."""

from __future__ import annotations

import os

import pyarrow.parquet as pq
import pytest

from pcss.cli import main




def _aliases(path):
    link = path.with_name("link.parquet")
    link.symlink_to(path.name)
    hard = path.with_name("hard.parquet")
    os.link(path, hard)
    return [str(path), str(link), str(hard)]


@pytest.mark.parametrize("command", [
    lambda src, out: ["features", src, out, "--radii", "1"],
    lambda src, out: ["convert", src, out],
    lambda src, out: ["rank", src, "--label", "class", "--method", "ig", "--out", out],
])
def test_a_command_never_writes_over_its_input(cloud, capsys, command):
    before = cloud.read_bytes()
    for alias in _aliases(cloud):
        assert main(command(str(cloud), alias)) == 2
        assert "the output is the input" in capsys.readouterr().err
        assert cloud.read_bytes() == before


def test_predict_refuses_to_write_over_its_model_or_cloud(cloud, tmp_path, capsys):
    model = tmp_path / "model.pcssmodel"
    model.write_bytes(b"not even read")
    for target in (cloud, model):
        before = target.read_bytes()
        assert main(["predict", str(model), str(cloud), str(target)]) == 2
        assert "the output is the input" in capsys.readouterr().err
        assert target.read_bytes() == before
    assert pq.read_table(cloud).num_rows == 500   # still the cloud the fixture wrote
