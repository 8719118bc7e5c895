"""Config validation: a wrong key or value stops the run with a message that names it."""

import copy
from pathlib import Path

import pytest
import yaml

from pcss.errors import ConfigError
from pcss.workflow import run_splits, validate_config

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def demo_config():
    with open(REPO_ROOT / "config" / "config.yaml") as fh:
        return yaml.safe_load(fh)


def test_demo_config_is_valid(demo_config):
    config = validate_config(copy.deepcopy(demo_config))
    assert config["seed"] == 42
    pairs = run_splits(config)
    assert ("synthetic_als", "test_area2") in pairs
    assert ("synthetic_mls", "test") in pairs


@pytest.mark.parametrize("mutate, needle", [
    (lambda c: c.update(sede=1), "sede"),
    (lambda c: c.update(seed=-3), "seed"),
    (lambda c: c["datasets"].update(nosuchset={}), "nosuchset"),
    (lambda c: c["datasets"]["autzen"].update(spilts=["train"]), "spilts"),
    (lambda c: c["datasets"]["autzen"].update(splits=["validation"]), "validation"),
    (lambda c: c["datasets"]["autzen"].update(class_map="nine_class"), "nine_class"),
    (lambda c: c["synthetic"]["als"].update(densty=3), "densty"),
])
def test_wrong_key_or_value_is_named(demo_config, mutate, needle):
    config = copy.deepcopy(demo_config)
    mutate(config)
    with pytest.raises(ConfigError, match=needle):
        validate_config(config)
