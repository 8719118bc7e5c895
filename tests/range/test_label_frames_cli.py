"""`pcss label-frames` as a user runs it: the scans' own labels are never replaced (nor read), a
folder is labelled scan by scan (every good one labelled, every bad one named, exit 2 when any
failed) and its mistakes come out as `pcss: error:`, exit 2."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from pcss.cli import main
from pcss.range.images import label_codes, write_images
from pcss.range.projection import SphericalProjection
from pcss.range.training import train_network

# One short training of a small U-Net on the point bands (no features to compute on each scan):
# the command's behaviour is under test, not the model's accuracy.
SETTINGS = {"network": "unet", "network_options": {"base_channels": 4}, "bands": ["x", "y", "z", "range"],
            "setting": "w256-points", "setting_label": "tiny",
            "training": {"epochs": 1, "steps_per_epoch": 1, "batch_size": 2, "lr": 0.01, "optimizer": "adam",
                         "seed": 1, "threads": 1},
            "loss": "cross_entropy", "class_weights": "median_frequency", "normalisation": "train",
            "augment": {"flip": False, "rotate": False}, "val_fraction": 0.34, "val_gap": 0, "seed": 1}


@pytest.fixture(scope="module")
def model(tiny_frames, tmp_path_factory):
    out = tmp_path_factory.mktemp("label_frames")
    ds = tiny_frames["dataset"]
    manifest = out / "images" / "manifest.json"
    write_images(tiny_frames["train"], manifest, SphericalProjection(64, 256, **ds.projection),
                 spec=tiny_frames["spec"], label_codes=label_codes(ds), progress=False)
    path = out / "unet.safetensors"
    train_network([manifest], None, path, SETTINGS, checkpoints=out / "ck", dataset="synthetic_frames",
                  progress=False)
    return path


@pytest.fixture()
def sequence(tiny_frames, tmp_path):
    """A copy of test sequence 01: velodyne/*.bin scans and their ground truth in labels/."""
    seq = tmp_path / "01"
    shutil.copytree(tiny_frames["root"] / "raw" / "sequences" / "01", seq)
    return seq


def _bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("out", ["labels", "velodyne"])
def test_the_scans_own_labels_are_never_written_over(model, sequence, capsys, out):
    """OUT_DIR the sequence's labels/ (or the scans' folder, where a label beside a scan is its
    truth too): refused before any work, the ground truth as it was."""
    truth = _bytes(sequence / "labels")
    assert main(["label-frames", str(model), str(sequence / "velodyne"), str(sequence / out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcss: error: ") and "the output is the input" in err and "Traceback" not in err, err
    assert _bytes(sequence / "labels") == truth
    assert not list((sequence / "velodyne").glob("*.label"))


def _link_folder(sequence, tmp_path):
    link = tmp_path / "velolink"
    link.symlink_to(sequence / "velodyne", target_is_directory=True)
    return link


def _linked_scans(sequence, tmp_path):
    """A real folder of links to the sequence's scans (the links' own folder has no labels/)."""
    folder = tmp_path / "picked" / "scans"
    folder.mkdir(parents=True)
    for scan in sorted((sequence / "velodyne").glob("*.bin")):
        (folder / scan.name).symlink_to(scan)
    return folder


@pytest.mark.parametrize("reach", [_link_folder, _linked_scans])
@pytest.mark.parametrize("out", ["labels", "velodyne"])
def test_scans_reached_through_links_keep_their_labels(model, sequence, tmp_path, capsys, reach, out):
    """The input side was compared as written: `velolink/` (a link to velodyne/) has no
    labels/ beside it, and the command wrote over the sequence's ground truth, exit 0."""
    truth = _bytes(sequence / "labels")
    scans = reach(sequence, tmp_path)
    assert main(["label-frames", str(model), str(scans), str(sequence / out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcss: error: ") and "the output is the input" in err and "Traceback" not in err, err
    assert _bytes(sequence / "labels") == truth
    assert not list((sequence / "velodyne").glob("*.label"))


def test_an_output_folder_reached_through_a_link_keeps_the_labels(model, sequence, tmp_path, capsys):
    truth = _bytes(sequence / "labels")
    link = tmp_path / "predicted"
    link.symlink_to(sequence / "labels", target_is_directory=True)
    assert main(["label-frames", str(model), str(sequence / "velodyne"), str(link)]) == 2
    assert "the output is the input" in capsys.readouterr().err
    assert _bytes(sequence / "labels") == truth


def test_a_model_that_is_a_named_pipe_is_refused_unopened(sequence, tmp_path, capsys, no_hang):
    import os

    fifo = tmp_path / "model.safetensors"
    os.mkfifo(fifo)
    assert main(["label-frames", str(fifo), str(sequence / "velodyne"), str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcss: error: {fifo}: is a named pipe (FIFO), not a regular file"), err


def test_a_wrong_sized_label_beside_a_good_scan_does_not_stop_it(model, sequence, tmp_path, capsys):
    scan = sequence / "velodyne" / "000000.bin"
    (sequence / "labels" / "000000.label").write_bytes(b"\0" * 40)   # 10 labels for some 30,000 points
    out = tmp_path / "predicted"
    assert main(["label-frames", str(model), str(scan), str(out)]) == 0, capsys.readouterr().err
    assert np.fromfile(out / "000000.label", np.uint32).size == scan.stat().st_size // 16
    assert "1 labelled, 0 failed" in capsys.readouterr().err


def test_a_folder_labels_every_good_scan_and_names_every_bad_one(model, sequence, tmp_path, capsys):
    scans = sequence / "velodyne"
    (scans / "000003.bin").write_bytes(b"")                                   # empty
    (scans / "000004.bin").write_bytes((scans / "000000.bin").read_bytes()[:100])   # truncated
    out = tmp_path / "predicted"
    assert main(["label-frames", str(model), str(scans), str(out)]) == 2
    err = capsys.readouterr().err
    assert f"pcss: error: {scans / '000003.bin'}: empty file (no points)" in err, err
    assert f"pcss: error: {scans / '000004.bin'}: truncated" in err
    assert err.rstrip().endswith(f"pcss: error: {scans}: 3 labelled, 2 failed") and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["000000.label", "000001.label", "000002.label"]


@pytest.mark.parametrize("options, words", [
    (["--threads", "-2"], "--threads: a number of threads from 1 to 1024, got -2"),
    (["--threads", "0"], "--threads: a number of threads from 1 to 1024, got 0"),
    (["--threads", "99999999999999999999"], "--threads: a number of threads from 1 to 1024"),
    (["--device", "tpu"], "device 'tpu'"),
])
def test_bad_options_are_named(model, sequence, tmp_path, capsys, options, words):
    out = tmp_path / "predicted"
    assert main(["label-frames", str(model), str(sequence / "velodyne"), str(out), *options]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pcss: error: ") and words in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("sidecar", ["[1, 2]", '{"kind": "range-image network"}', "{not json"])
def test_a_model_with_an_unusable_sidecar_is_named(model, sequence, tmp_path, capsys, sidecar):
    broken = tmp_path / "broken.safetensors"
    shutil.copy(model, broken)
    broken.with_suffix(".json").write_text(sidecar)
    assert main(["label-frames", str(broken), str(sequence / "velodyne"), str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pcss: error: {broken.with_suffix('')}") and "Traceback" not in err, err
