"""Names and paths of the registry stay inside it: a dataset name is a registry name, never a path
out of the registry folders, and every path an entry gives under its location stays there. Each
refusal names the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pcss.datasets.registry import BUILTIN_DATASETS, load_dataset
from pcss.errors import ConfigError
from pcss.workflow import validate_config


def _entry(name: str) -> dict:
    return yaml.safe_load((BUILTIN_DATASETS / f"{name}.yaml").read_text())


@pytest.fixture()
def outside(tmp_path):
    """A valid entry x.yaml two folders above a user's registry folder."""
    registry = tmp_path / "a" / "b"
    registry.mkdir(parents=True)
    (tmp_path / "x.yaml").write_text(yaml.safe_dump({**_entry("autzen"), "name": "x"}))
    return registry


@pytest.mark.parametrize("name", ["../../x", "a/../../../x", "/etc/x", "X"])
def test_a_dataset_name_is_never_a_path(outside, name):
    with pytest.raises(ConfigError, match=f"{name!r} is not a dataset name"):
        load_dataset(name, [outside])


@pytest.mark.parametrize("name", ["../../x", "../../x.yaml"])
def test_a_run_config_names_datasets_by_registry_name(outside, name):
    config = {"datasets": {name: {}}, "dataset_dirs": [str(outside)]}
    with pytest.raises(ConfigError, match=f"config: datasets/{name}: {name!r} is not a dataset name"):
        validate_config(config)


def _user_entry(tmp_path, name: str, **changes) -> Path:
    doc = {**_entry(name), **changes}
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path


@pytest.mark.parametrize("path", ["../../", "../elsewhere/part.xyz_label_conf", "mls/../../x", "/etc/passwd"])
def test_a_sample_file_stays_under_its_location(tmp_path, path):
    sample = _entry("oakland_sample")["sample"]
    sample["files"][0]["path"] = path
    registry = _user_entry(tmp_path, "oakland_sample", sample=sample)
    with pytest.raises(ConfigError, match=f"sample/files/0/path: {path!r} leaves the dataset's location"):
        load_dataset("oakland_sample", [registry])


def test_split_files_list_files_and_archive_folders_stay_under_the_location(tmp_path):
    registry = _user_entry(tmp_path, "autzen", splits={"train": [{"files": ["../../*.las"]}]})
    with pytest.raises(ConfigError, match="splits/train/0/files/0: '../../\\*.las' leaves"):
        load_dataset("autzen", [registry])
    registry = _user_entry(tmp_path, "rellis3d", splits={"train": [{"list_file": "../pt_train.lst"}]})
    with pytest.raises(ConfigError, match="splits/train/0/list_file: '../pt_train.lst' leaves"):
        load_dataset("rellis3d", [registry])
    source = _entry("oakland")["source"]
    source["archives"][1]["extract_to"] = "../validation"
    registry = _user_entry(tmp_path, "oakland", source=source)
    with pytest.raises(ConfigError, match="source/archives/1/extract_to: '../validation' leaves"):
        load_dataset("oakland", [registry])


def test_a_split_list_names_scans_under_the_location(tmp_path):
    root = tmp_path / "rellis"
    root.mkdir()
    (root / "pt_train.lst").write_text("00000/os1/000000.bin 00000/labels/000000.label\n"
                                       "../../elsewhere/000001.bin ../../elsewhere/000001.label\n")
    registry = _user_entry(tmp_path, "rellis3d", location=str(root))
    with pytest.raises(ConfigError, match="pt_train.lst: line 2: '../../elsewhere/000001.bin' leaves"):
        load_dataset("rellis3d", [registry]).split_files("train", must_exist=False)


def test_a_subsets_config_by_name_is_a_dataset_name(tmp_path):
    from pcss.selection.config import load_subsets_config

    with pytest.raises(ConfigError, match="subsets config: '../../x' is not a dataset name"):
        load_subsets_config("../../x")
