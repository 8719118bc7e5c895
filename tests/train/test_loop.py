"""fit: it learns, resumes bit for bit, refuses a foreign checkpoint, keeps the best epoch, writes its history."""

from __future__ import annotations

import json
import logging
import re

import numpy as np
import pytest
import torch

from pcss.errors import ConfigError
from pcss.train import (History, TrainConfig, WeightedCrossEntropy, fit, holdout, load_weights,
                        predict_logits)

N_CLASSES = 3
FAST = dict(optimizer="adam", lr=0.02, batch_size=8, seed=3, device="cpu", threads=1)


def ce(logits, target):
    return torch.nn.functional.cross_entropy(logits, target, ignore_index=-1)


def train(model, data, val, workdir, loss=ce, **settings):
    config = TrainConfig(**{**FAST, **settings})
    return fit(model, data, val, loss=loss, config=config, workdir=workdir, n_classes=N_CLASSES,
               progress=False)


def weights_of(path):
    return load_weights(path)[0]


def same_state(a, b):
    assert a.keys() == b.keys()
    return all(torch.equal(a[k].cpu(), b[k].cpu()) for k in a)


def losses(history):
    return [(e["epoch"], e["train_loss"], e["val_loss"], e["val_miou"], e["lr"]) for e in history.epochs]


def test_training_lowers_the_loss_and_beats_the_majority_class(bands, net, tmp_path):
    data, test = bands(64, seed=1), bands(16, seed=2)
    train_part, val_part = holdout(data, 0.25, seed=0)
    history = train(net(), train_part, val_part, tmp_path, epochs=6)

    # benchmarks/threshold_spread.py train_loop (4 data / weight seeds x 1 / 2 threads): loss ratio
    # 0.336 +- 0.028 (13 sd below 0.7); accuracy minus the majority's (0.34-0.37) 0.548 +- 0.025
    # (14 sd above 0.2); best validation mIoU 0.816 +- 0.058 (5.4 sd above 0.5); an untrained
    # net: ratio 1, the majority's accuracy at best
    assert history.train_losses[-1] < 0.7 * history.train_losses[0]
    model = net()
    model.load_state_dict(weights_of(history.best_weights))
    logits = torch.cat(list(predict_logits(model, test, batch_size=5, device="cpu")))
    assert logits.dtype == torch.float32 and logits.shape == (16, N_CLASSES, 8, 8)
    truth = test.y
    counted = truth != -1
    accuracy = (logits.argmax(1)[counted] == truth[counted]).float().mean().item()
    majority = np.bincount(truth[counted].numpy()).max() / counted.sum().item()
    assert accuracy > majority + 0.2, (accuracy, majority)
    assert history.best_val_miou > 0.5


@pytest.mark.parametrize("steps", [None, 3])
def test_resumed_run_is_bit_identical_to_an_uninterrupted_one(bands, net, tmp_path, caplog, steps):
    def run(epochs, folder):
        data, val = bands(20, seed=4, augment=True), bands(6, seed=5)
        return train(net(), data, val, tmp_path / folder, epochs=epochs, steps_per_epoch=steps,
                     optimizer="sgd", lr=0.05, lr_decay=0.8, batch_size=6, grad_clip=1.0)

    whole = run(4, "whole")
    run(2, "resumed")
    with caplog.at_level(logging.INFO, logger="pcss.train"):
        resumed = run(4, "resumed")

    assert "resuming from epoch 3/4" in caplog.text
    assert losses(resumed) == losses(whole)
    assert [e["epoch"] for e in resumed.epochs] == [1, 2, 3, 4]
    last = [torch.load(h.last_checkpoint, weights_only=True)["model"] for h in (whole, resumed)]
    assert same_state(*last)
    assert same_state(weights_of(whole.best_weights), weights_of(resumed.best_weights))
    assert resumed.best_epoch == whole.best_epoch


def test_a_run_killed_mid_epoch_resumes_to_the_same_result(bands, net, tmp_path):
    val = bands(6, seed=5)
    whole = train(net(), bands(20, seed=4, augment=True), val, tmp_path / "whole", epochs=4)
    with pytest.raises(KeyboardInterrupt):
        train(net(), bands(20, seed=4, augment=True, fail_at_epoch=3), val, tmp_path / "killed", epochs=4)
    assert History.read(tmp_path / "killed" / "history.json").epochs[-1]["epoch"] == 2

    resumed = train(net(), bands(20, seed=4, augment=True), val, tmp_path / "killed", epochs=4)
    assert losses(resumed) == losses(whole)
    assert same_state(torch.load(whole.last_checkpoint, weights_only=True)["model"],
                      torch.load(resumed.last_checkpoint, weights_only=True)["model"])


def test_a_finished_training_returns_its_history_without_training(bands, net, tmp_path):
    first = train(net(), bands(12), None, tmp_path, epochs=2)
    stamp = first.last_checkpoint.stat().st_mtime_ns
    data = bands(12)
    model = net(seed=99)
    again = train(model, data, None, tmp_path, epochs=2)

    assert data.reads == 0 and first.last_checkpoint.stat().st_mtime_ns == stamp
    assert losses(again) == losses(first)
    assert same_state(model.state_dict(), torch.load(first.last_checkpoint, weights_only=True)["model"])


def test_a_checkpoint_of_another_training_is_refused_naming_the_file(bands, net, tmp_path):
    train(net(), bands(12), None, tmp_path, epochs=1)
    with pytest.raises(ConfigError, match=r"last\.pt.*lr: 0\.02 -> 0\.05.*delete the folder"):
        train(net(), bands(12), None, tmp_path, epochs=2, lr=0.05)
    with pytest.raises(ConfigError, match=r"last\.pt.*parameters"):
        train(net(width=4), bands(12), None, tmp_path, epochs=2)
    with pytest.raises(ConfigError, match=r"last\.pt.*loss"):
        train(net(), bands(12), None, tmp_path, epochs=2, loss=WeightedCrossEntropy([1, 2, 1]))
    with pytest.raises(ConfigError, match=r"last\.pt.*items\.train: 12 -> 13"):
        train(net(), bands(13), None, tmp_path, epochs=2)
    # the refusals changed nothing: the first training still resumes
    assert len(train(net(), bands(12), None, tmp_path, epochs=2).epochs) == 2


def test_asking_for_fewer_epochs_than_trained_is_refused(bands, net, tmp_path):
    train(net(), bands(12), None, tmp_path, epochs=2)
    with pytest.raises(ConfigError, match=r"last\.pt: holds 2 trained epochs, the config asks for 1"):
        train(net(), bands(12), None, tmp_path, epochs=1)


def test_best_weights_are_those_of_the_best_validation_epoch(bands, net, tmp_path):
    # From epoch 4 on the training labels swap classes 0 and 2: validation mIoU falls.
    def data():
        return bands(32, seed=6, swap_from_epoch=4)

    val = bands(8, seed=7)
    history = train(net(), data(), val, tmp_path / "long", epochs=6)
    mious = [e["val_miou"] for e in history.epochs]
    assert history.best_epoch == 1 + int(np.argmax(mious)) < 6
    assert history.best_val_miou == max(mious)
    side = json.loads((tmp_path / "long" / "best.json").read_text())
    assert side["training"]["epoch"] == history.best_epoch
    assert side["architecture"].endswith("TinyNet") and side["n_classes"] == N_CLASSES

    # the same training stopped at the best epoch has exactly those weights (training is deterministic)
    short = train(net(), data(), val, tmp_path / "short", epochs=history.best_epoch)
    assert same_state(weights_of(history.best_weights),
                      torch.load(short.last_checkpoint, weights_only=True)["model"])


def test_without_validation_the_best_weights_are_the_last_epochs(bands, net, tmp_path):
    model = net()
    history = train(model, bands(12), None, tmp_path, epochs=2)
    assert history.best_epoch == 2 and history.best_val_miou is None
    assert all(e["val_miou"] is None and e["val_loss"] is None for e in history.epochs)
    assert same_state(weights_of(history.best_weights), model.state_dict())


def test_history_json(bands, net, tmp_path):
    config = TrainConfig(**{**FAST, "epochs": 3, "lr_decay": 0.5})
    history = fit(net(), bands(16), bands(4, seed=9), loss=ce, config=config, workdir=tmp_path / "w",
                  n_classes=N_CLASSES, progress=False)
    doc = json.loads((tmp_path / "w" / "history.json").read_text())

    assert doc["format"] == "pcss-train-history" and doc["format_version"] == 1
    assert doc["config"] == config.to_dict() and doc["device"] == "cpu"
    assert [e["epoch"] for e in doc["epochs"]] == [1, 2, 3]
    assert [e["lr"] for e in doc["epochs"]] == pytest.approx([0.02, 0.01, 0.005])
    for e in doc["epochs"]:
        assert set(e) == {"epoch", "train_loss", "val_loss", "val_miou", "lr", "seconds"}
        assert e["train_loss"] > 0 and e["val_loss"] > 0 and 0 <= e["val_miou"] <= 1 and e["seconds"] >= 0
    assert doc["best_epoch"] == history.best_epoch
    assert doc["best_val_miou"] == max(e["val_miou"] for e in doc["epochs"])
    assert History.read(tmp_path / "w" / "history.json") == history
    assert sorted(p.name for p in (tmp_path / "w").iterdir()) == [
        "best.json", "best.safetensors", "history.json", "last.pt"]


def test_validation_miou_is_one_confusion_matrix_over_all_items(bands, tmp_path):
    class Constant(torch.nn.Module):
        """Predicts class 1 everywhere (and trains nothing useful)."""

        def __init__(self):
            super().__init__()
            self.bias = torch.nn.Parameter(torch.tensor([0.0, 5.0, 0.0]))

        def forward(self, x):
            return self.bias.view(1, 3, 1, 1).expand(x.shape[0], 3, *x.shape[2:]) + 0 * x[:, :1]

    val = bands(5, seed=8)
    history = train(Constant(), bands(4), val, tmp_path, epochs=1, lr=1e-9, optimizer="sgd",
                    batch_size=2)
    counted = val.y[val.y != -1]
    share = (counted == 1).float().mean().item()
    assert history.epochs[0]["val_miou"] == pytest.approx(share / 3)   # IoU of class 1 = its share; 0, 0


def test_set_epoch_is_called_before_each_epoch_also_through_a_subset(bands, net, tmp_path):
    data = bands(12)
    part, _ = holdout(data, 0.25, seed=1)
    train(net(), part, None, tmp_path, epochs=3)
    assert data.epochs_seen == [1, 2, 3]


def test_bad_targets_and_logits_are_named(bands, net, tmp_path):
    data = bands(4)
    data.y[0, 0, 0] = 7
    with pytest.raises(ValueError, match=r"epoch 1/1, training: target class id\(s\) \[7\] outside 0\.\.2"):
        train(net(), data, None, tmp_path / "a", epochs=1)
    with pytest.raises(ValueError, match="returns 3 classes at dim 1, n_classes is 4"):
        fit(net(), bands(4), None, loss=ce, config=TrainConfig(**{**FAST, "epochs": 1}),
            workdir=tmp_path / "b", n_classes=4, progress=False)
    with pytest.raises(ValueError, match="training data is empty"):
        train(net(), bands(0), None, tmp_path / "c", epochs=1)


def test_a_nan_loss_stops_the_training(bands, net, tmp_path):
    data = bands(8)
    data.x[:] = float("nan")
    with pytest.raises(FloatingPointError, match="the loss is nan"):
        train(net(), data, None, tmp_path, epochs=1)


def test_predict_logits_keeps_data_order_and_equals_the_model_in_eval_mode(bands, net):
    model, data = net(), bands(7)
    batches = list(predict_logits(model, data, batch_size=3, device="cpu"))
    assert [b.shape[0] for b in batches] == [3, 3, 1]
    with torch.no_grad():
        expected = model.eval()(data.x)
    assert torch.allclose(torch.cat(batches), expected, atol=1e-6)
    # items may also be the inputs themselves
    plain = torch.utils.data.TensorDataset(data.x)
    got = torch.cat(list(predict_logits(model, plain, batch_size=4, device="cpu",
                                        collate_fn=lambda items: torch.stack([i[0] for i in items]))))
    assert torch.allclose(got, expected, atol=1e-6)


def test_tuple_inputs_are_passed_as_arguments(tmp_path):
    class Two(torch.utils.data.Dataset):
        def __len__(self):
            return 6

        def __getitem__(self, i):
            x = torch.full((1, 4), float(i))
            return {"inputs": (x, -x), "target": torch.full((4,), i % 2)}

    class Add(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.conv = torch.nn.Conv1d(1, 2, 1)

        def forward(self, a, b):
            return self.conv(a) + self.conv(b)

    history = fit(Add(), Two(), Two(), loss=ce, config=TrainConfig(**{**FAST, "epochs": 1}),
                  workdir=tmp_path, n_classes=2, progress=False)
    assert len(history.epochs) == 1


def test_worker_processes_give_the_same_training(bands, net, tmp_path):
    def run(workers):
        return train(net(), bands(12, seed=4, augment=True), bands(4, seed=5), tmp_path / str(workers),
                     epochs=2, batch_size=4, num_workers=workers)

    in_process, with_workers = run(0), run(2)
    assert losses(with_workers) == losses(in_process)
    assert same_state(weights_of(in_process.best_weights), weights_of(with_workers.best_weights))


def test_progress_bar_on_stderr_and_one_log_line_per_epoch(bands, net, tmp_path, capsys, caplog):
    config = TrainConfig(**{**FAST, "epochs": 2})
    with caplog.at_level(logging.INFO, logger="pcss.train"):
        fit(net(), bands(8), bands(4, seed=9), loss=ce, config=config, workdir=tmp_path, n_classes=N_CLASSES,
            describe="unet R1")
    lines = [r.getMessage() for r in caplog.records if r.name == "pcss.train"]
    assert len(lines) == 3 and lines[0].startswith("unet R1: training on cpu: 8 items, 4 validation items")
    assert re.fullmatch(r"unet R1: epoch 2/2 loss \d+\.\d{3} val mIoU \d\.\d{3} \(\d+\.\d s\)", lines[2])
    err = capsys.readouterr().err
    assert "unet R1 epoch 1/2" in err and "loss=" in err
    fit(net(), bands(8), None, loss=ce, config=TrainConfig(**{**FAST, "epochs": 1}), workdir=tmp_path / "quiet",
        n_classes=N_CLASSES, progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float16])
def test_the_mixed_precision_path_trains_and_resumes(bands, net, tmp_path, monkeypatch, dtype):
    """CUDA's path (autocast, channels-last, fp16 with a GradScaler) exercised on the CPU."""
    from pcss.train import device as device_module, loop

    placement = device_module.Placement(torch.device("cpu"), dtype, channels_last=True)
    monkeypatch.setattr(loop.Placement, "for_device", classmethod(lambda cls, *a, **k: placement))
    first = train(net(), bands(16), bands(4, seed=9), tmp_path, epochs=1, grad_clip=1.0)
    resumed = train(net(), bands(16), bands(4, seed=9), tmp_path, epochs=2, grad_clip=1.0)
    assert len(resumed.epochs) == 2 and resumed.epochs[0] == first.epochs[0]
    assert all(np.isfinite(e["train_loss"]) for e in resumed.epochs)
    scaler = torch.load(first.last_checkpoint, weights_only=True)["scaler"]
    assert bool(scaler) == (dtype == torch.float16)


def test_element_wise_clipping_bounds_every_gradient_entry(bands, net, tmp_path):
    """SGD at lr 1 without momentum moves each parameter by its gradient: with grad_clip_value
    0.01 no entry moves by more, where the unclipped step moves some by far more."""
    def moved(**clip):
        torch.manual_seed(0)
        model = net()
        before = {k: v.detach().clone() for k, v in model.named_parameters()}
        train(model, bands(8), None, tmp_path / str(clip), epochs=1, optimizer="sgd", lr=1.0, momentum=0.0,
              batch_size=8, loss=lambda logits, target: 1000 * ce(logits, target), **clip)
        return max(float((p.detach() - before[k]).abs().max()) for k, p in model.named_parameters())

    assert moved() > 0.1
    assert moved(grad_clip_value=0.01) <= 0.01 + 1e-7
