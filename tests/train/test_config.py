"""TrainConfig validation, pick_device, holdout and the order of the batches."""

from __future__ import annotations

import pytest
import torch

from pcss.errors import ConfigError
from pcss.train import TrainConfig, holdout, pick_device
from pcss.train.loop import EpochBatches


def test_from_dict_round_trip_and_defaults():
    config = TrainConfig.from_dict({"epochs": 3, "optimizer": "adam", "lr": 1, "steps_per_epoch": 5})
    assert config.lr == 1.0 and isinstance(config.lr, float)
    assert TrainConfig.from_dict(config.to_dict()) == config
    defaults = TrainConfig()
    assert (defaults.epochs, defaults.optimizer, defaults.lr, defaults.momentum, defaults.batch_size) == \
        (20, "sgd", 0.001, 0.9, 16)


def test_a_typo_is_a_config_error_naming_the_key():
    with pytest.raises(ConfigError, match=r"unknown training setting 'epochz' \(did you mean 'epochs'\?\)"):
        TrainConfig.from_dict({"epochz": 3})
    with pytest.raises(ConfigError, match="must be a mapping"):
        TrainConfig.from_dict([("epochs", 3)])


@pytest.mark.parametrize("key, value", [
    ("epochs", 0), ("epochs", 2.0), ("epochs", True), ("optimizer", "rmsprop"), ("lr", 0), ("lr", -1e-3),
    ("lr", float("nan")), ("momentum", 1.0), ("weight_decay", -1), ("lr_decay", 0), ("lr_decay", 1.5),
    ("batch_size", 0), ("steps_per_epoch", 0), ("seed", -1), ("device", "gpu"), ("device", "cuda:x"),
    ("amp", "yes"), ("grad_clip", 0), ("num_workers", -1), ("threads", 0), ("lr", "0.001"),
    ("lr_steps", [3, 2]), ("lr_steps", [0]), ("lr_steps", [2, 2]), ("lr_steps", 5), ("lr_steps", [1.5]),
    ("grad_clip_value", 0), ("grad_clip_value", float("inf")),
])
def test_bad_values_are_config_errors_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=f"training setting '{key}'"):
        TrainConfig.from_dict({key: value})


def test_a_step_schedule_multiplies_the_rate_after_each_step_and_clipping_is_element_wise():
    from pcss.train.loop import _scheduler

    config = TrainConfig(lr=0.01, lr_decay=0.7, lr_steps=[2, 3], optimizer="adam", grad_clip_value=0.5)
    assert config.lr_steps == (2, 3) and TrainConfig.from_dict(config.to_dict()) == config
    param = torch.nn.Parameter(torch.zeros(3))
    optimizer = torch.optim.Adam([param], lr=config.lr)
    scheduler = _scheduler(optimizer, config)
    rates = []
    for _ in range(5):                      # fit steps the schedule after every epoch
        rates.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    assert rates == pytest.approx([0.01, 0.01, 0.007, 0.0049, 0.0049])
    exponential = _scheduler(torch.optim.SGD([param], lr=1.0), TrainConfig(lr=1.0, lr_decay=0.5))
    assert isinstance(exponential, torch.optim.lr_scheduler.ExponentialLR)


def test_pick_device():
    assert pick_device("cpu") == torch.device("cpu")
    assert pick_device("auto") == torch.device("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ConfigError, match="cpu or cuda only"):
        pick_device("meta")
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="no CUDA GPU"):
            pick_device("cuda:0")


def test_holdout_is_a_deterministic_partition():
    data = list(range(10))
    train, val = holdout(data, 0.3, seed=5)
    assert len(val) == 3 and len(train) == 7
    assert sorted(train.indices + val.indices) == data
    assert train.indices == sorted(train.indices) and val.indices == sorted(val.indices)
    again = holdout(data, 0.3, seed=5)
    assert (again[0].indices, again[1].indices) == (train.indices, val.indices)
    assert holdout(data, 0.3, seed=6)[1].indices != val.indices
    assert len(holdout(list(range(3)), 0.01, seed=0)[1]) == 1
    with pytest.raises(ConfigError, match="fraction"):
        holdout(data, 1.0, seed=0)
    with pytest.raises(ValueError, match="at least 2 items"):
        holdout([1], 0.5, seed=0)


def test_one_pass_per_epoch_reshuffled():
    epochs = [[i for batch in EpochBatches(10, 4, seed=1, epoch=e) for i in batch] for e in (1, 2)]
    assert [len(b) for b in EpochBatches(10, 4, seed=1, epoch=1)] == [4, 4, 2]
    assert all(sorted(order) == list(range(10)) for order in epochs)
    assert epochs[0] != epochs[1]
    assert epochs[0] == [i for b in EpochBatches(10, 4, seed=1, epoch=1) for i in b]


def test_steps_per_epoch_draws_every_item_once_before_any_twice():
    stream = [i for e in range(1, 6) for batch in EpochBatches(7, 3, seed=2, epoch=e, steps=2) for i in batch]
    assert len(stream) == 5 * 2 * 3
    for start in range(0, 28, 7):
        assert sorted(stream[start:start + 7]) == list(range(7))
    assert len(EpochBatches(7, 3, seed=2, epoch=1, steps=2)) == 2
