"""``pcss import-model open3d-ml CHECKPOINT --config CONFIG OUT``: a published RandLA-Net as a pcss model.

    pcss import-model open3d-ml randlanet_toronto3d_202201071330utc.pth --config randlanet_toronto3d \\
        toronto3d.safetensors
    pcss predict toronto3d.safetensors my_street.laz labelled.laz

CHECKPOINT is an Open3D-ML RandLA-Net checkpoint (``.pth``: its model zoo's, listed in
Open3D-ML's README, or one its pipeline wrote); CONFIG the Open3D-ML config it was trained
with: the name of one Open3D-ML 0.20 ships (randlanet_toronto3d, randlanet_semantic3d,
randlanet_s3dis, randlanet_parislille3d, randlanet_semantickitti; randlanet_pandaset is
refused) or the path of such a YAML file. OUT (``.safetensors``) gets the weights, and its JSON
sidecar beside it what ``pcss predict`` needs: the source dataset's class names (and its label
of each class index, the ignored label), the input columns and their scaling, the grid, points
per patch, neighbours and sampling ratios, and the frame the dataset class put points in (the
offset subtracted, the axes each patch is centred on).

The checkpoint is read with ``torch.load(weights_only=True)``: one holding a pickled object
beyond tensors and numbers is refused, naming it, and nothing in it runs. A config whose inputs
or preprocessing pcss cannot represent is refused naming the key. Either way nothing is written.
"""

from __future__ import annotations

import argparse
import sys

SOURCES = ("open3d-ml",)


def add_import_model_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser("import-model", help="a published Open3D-ML RandLA-Net checkpoint as a pcss model",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", choices=SOURCES, help="where the checkpoint comes from")
    p.add_argument("checkpoint", help="the checkpoint (.pth)")
    p.add_argument("output", help="the pcss model (.safetensors; its .json sidecar is written beside it)")
    p.add_argument("--config", required=True,
                   help="the Open3D-ML config: a shipped config's name (randlanet_toronto3d) or a YAML file")
    p.set_defaults(run=run_import_model)
    return p


def run_import_model(args: argparse.Namespace) -> None:
    from pcss.points.open3d_ml_import import import_open3d_ml

    sidecar = import_open3d_ml(args.checkpoint, args.config, args.output)
    imported = sidecar["imported"]
    for note in imported["notes"]:
        print(f"pcss import-model: note: {note}", file=sys.stderr)
    classes = ", ".join(f"{i} {name}" for i, name in enumerate(sidecar["class_names"]))
    ignored = ", ".join(f"{d['id']} {d['name']}" for d in imported["ignored_labels"]) or "none"
    print(f"{args.output}: RandLA-Net of {imported['source']} {imported['config']} ({imported['dataset_class']}, "
          f"{sidecar['parameters']:,} parameters{_epoch(imported['epoch'])}); class index: {classes} "
          f"(the dataset's labels {imported['label_ids']}; ignored: {ignored}); inputs: {imported['inputs']}; "
          f"frame: {imported['frame']}")


def _epoch(epoch: int | None) -> str:
    return "" if epoch is None else f", epoch {epoch}"
