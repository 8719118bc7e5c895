"""``pcss label-frames MODEL INPUT OUT_DIR``: label LiDAR frames with a trained range-image model.

    pcss label-frames results/range/models/rellis3d/w512-m50-features/segunet3d.safetensors \\
        scans/ labels/

INPUT is one SemanticKITTI-layout scan (``.bin``: float32 x, y, z, remission) or a folder of
them; OUT_DIR receives one ``.label`` per scan (uint32, the semantic id in the low 16 bits, as
SemanticKITTI writes them), each point labelled, hidden ones (several points in one pixel) and
no-returns included. The scans' own labels are not read, and OUT_DIR may not be where they lie
(the sequence's ``labels/`` folder, or beside the scans): refused before any work. In a folder
every good scan is labelled and each bad one (empty, truncated...) named; the command ends with
"N labelled, M failed" and exits with 2 when any failed.

What the model was trained with is applied as stored in its JSON sidecar:
the projection (image size, field of view or the sensor's ring/column grid), the feature
neighbourhood of its geometric bands (computed on each scan, no-returns left out), the band
normalisation and RangeNet++'s KNN post-processing (``--no-knn`` for the pixels' labels alone).

Label values: the dataset's own ids (``--codes raw``, the default when the model stores them:
the lowest raw id of each class, e.g. RELLIS-3D grass 3) or the class index (``--codes index``);
points the model cannot see (zero range) get 0. Loading the model executes nothing (safetensors
and JSON).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from pcss.errors import CloudFormatError, ConfigError


def add_label_frames_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser("label-frames", help="label LiDAR frames (.bin) with a range-image model (Chapter 3)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", help="model weights (.safetensors) with their .json sidecar")
    p.add_argument("input", help="a .bin scan or a folder of them")
    p.add_argument("output", help="folder for the .label files")
    p.add_argument("--codes", choices=("auto", "raw", "index"), default="auto",
                   help="raw dataset ids (default when stored) or class indices")
    p.add_argument("--no-knn", action="store_true", help="skip the KNN post-processing")
    p.add_argument("--device", default="auto", help="auto (CUDA when present), cpu, cuda")
    p.add_argument("--threads", type=int, help="CPU threads (default: all cores)")
    p.set_defaults(run=run_label_frames)
    return p


def scans(path: Path) -> list[Path]:
    from pcss.io.inputs import input_file

    if path.is_dir():
        found = sorted(path.glob("*.bin"))
        if not found:
            raise CloudFormatError(path, "folder holds no .bin scans")
        return found   # each one is checked as it is read: a bad one is named, the others labelled
    return [input_file(path)]


def label_targets(inputs: list[Path], out: Path, model: str) -> list[Path]:
    """The .label file of each scan in ``out``; ConfigError before any work when one would
    replace a file the command reads, or the ground truth of any scan (its own .label, in the
    scan's label folder or beside it, where it would also be read as the truth afterwards).

    Compared by real path: a scan reached through a link (the folder given, or the scan itself)
    has its ground truth beside its target, so each scan's truth is looked for both where its
    given path and where its real path put it."""
    from pcss.io.atomic import refuse_overwriting
    from pcss.io.kitti import label_path_for

    sidecar = Path(model).with_suffix(".json")
    read = [model, sidecar]
    for scan in inputs:
        for path in dict.fromkeys((scan, Path(os.path.realpath(scan)))):
            read += [path, label_path_for(path), path.with_suffix(".label")]
    targets = [out / f"{scan.stem}.label" for scan in inputs]
    refuse_overwriting(targets, read)
    return targets


def run_label_frames(args: argparse.Namespace) -> None:
    from pcss.io.inputs import input_file, optional_input_file
    from pcss.train import pick_device

    logging.basicConfig(level=logging.INFO, format="pcss label-frames: %(message)s")
    inputs = scans(Path(args.input))
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: output must be a folder")
    outputs = label_targets(inputs, out, args.model)
    input_file(args.model, cloud=False)   # before torch opens them: a named pipe would hang the read
    optional_input_file(Path(args.model).with_suffix(".json"), cloud=False)
    if args.threads:
        import torch
        torch.set_num_threads(args.threads)
    model, sidecar = _load(args.model)
    device = pick_device(args.device)
    model.to(device)
    codes = args.codes
    if codes == "auto":
        codes = "raw" if sidecar.get("label_codes") else "index"
    if codes == "raw" and not sidecar.get("label_codes"):
        raise ConfigError(f"{args.model}: the model stores no raw label ids; use --codes index")
    out.mkdir(parents=True, exist_ok=True)
    options = dict(codes=codes, knn=not args.no_knn, device=device, threads=args.threads)
    failed = sum(not _label_one(model, sidecar, scan, target, options) for scan, target in zip(inputs, outputs))
    summary = f"{len(inputs) - failed} labelled, {failed} failed"
    if failed:   # every good scan is labelled first; the batch still fails (exit 2)
        raise CloudFormatError(args.input, summary)
    print(f"pcss label-frames: {summary}", file=sys.stderr)


def _load(path: str):
    """The range model and its sidecar; ConfigError naming the file for anything unusable."""
    from pcss.range.evaluation import load_range_model

    try:
        return load_range_model(path)
    except ValueError as exc:   # ModelFileError, another kind of model: the message names the file
        raise ConfigError(str(exc)) from None
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: its sidecar does not describe a range network ({exc!r} missing "
                          "or malformed)") from None
    except RuntimeError as exc:   # weights of another architecture than the sidecar says
        raise ConfigError(f"{path}: the weights do not fit the sidecar's architecture ({exc})") from None


def _label_one(model, sidecar, scan: Path, target: Path, options) -> bool:
    """Label one scan; a bad one (empty, truncated, unreadable) is named and False returned."""
    from pcss.range.scans import label_scan

    try:
        n, seen = label_scan(model, sidecar, scan, target, **options)
    except CloudFormatError as exc:
        print(f"pcss: error: {exc}", file=sys.stderr)
        return False
    except OSError as exc:
        print(f"pcss: error: {exc.filename or scan}: {exc.strerror or exc}", file=sys.stderr)
        return False
    print(f"{target}: {n} points ({seen} with a pixel)", file=sys.stderr)
    return True
