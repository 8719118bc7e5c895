"""Measure OA of the eight classifiers x five supports on Autzen (a measurement, run by hand).

    .venv/bin/python benchmarks/classic_autzen.py [--threads 2] [--sample N] [--spec r0.5-1-1.5-2-3]

Registry split (pcss/data/datasets/autzen.yaml: train x < 636700 ft, test x >= 636700 ft), class
map three_class (6 building, 5 vegetation, 2 ground; 1 ignored), coordinates x 0.3048 to
metres, Chapter 2's 13 features per support, registry default hyper-parameters, seed 0.
Prints one line per (support, classifier): OA, mIoU, per-class F1, train and test seconds.
"""

from __future__ import annotations

import argparse
import os
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa

from pcss.classic import ORDER, build_classifier, fit_model, point_set, predict, training_set
from pcss.classic.normalise import MODES, normalise
from pcss.datasets.registry import load_dataset
from pcss.features import Neighbourhood, compute_features
from pcss.io import read
from pcss.results.metrics import confusion_matrix, metrics_dict


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sample", type=int, default=None, help="training sample size (default: all)")
    ap.add_argument("--spec", default="r0.5-1-1.5-2-3")
    ap.add_argument("--classifiers", default=",".join(ORDER))
    ap.add_argument("--normalisation", default="train", choices=MODES,
                    help="pcss.classic.normalise mode (per-cloud: each side's own statistics)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore")   # MLP / LR convergence notes; the numbers are what count
    data = Path(os.environ.get("PCSS_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
    ds = load_dataset("autzen")
    cut = ds.parts("test")[0].region["xmin"]
    cloud = read(data / "als" / "autzen_class.las")
    lookup, _ = ds.class_map().lookup()
    label = cloud.column("label").to_numpy()
    cls = np.where(label < len(lookup), lookup[np.clip(label, 0, len(lookup) - 1)], -1).astype(np.int32)
    xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"]) * ds.to_metres
    features = pa.table(compute_features(xyz, args.spec, threads=args.threads))
    x = cloud.column("x").to_numpy()
    tiles = {side: pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "class": cls,
                             "core": mask.astype(np.uint8)})
             for side, mask in (("train", x < cut), ("test", x >= cut))}
    names = list(ds.class_map().names)
    for scale in Neighbourhood.parse(args.spec).scales:
        train = training_set([features], [tiles["train"]], scale, size=args.sample, seed=0)
        test = point_set([features], [tiles["test"]], scale)
        base = float(np.mean(test.y == np.bincount(train.y).argmax())) if len(test) else float("nan")
        print(f"{scale}: train {len(train)}, test {len(test)} points; majority baseline "
              f"{100 * base:.2f}%; dropped test {test.dropped}", flush=True)
        for clf in args.classifiers.split(","):
            if len(test) < 10:
                print(f"  {clf:4s} skipped: {len(test)} test points with defined features")
                continue
            model = build_classifier(clf, threads=args.threads, seed=0)
            mode = args.normalisation
            train_s = fit_model(model, normalise(train.X, mode, train.stats), train.y, threads=args.threads)
            pred, test_s = predict(model, normalise(test.X, mode, test.stats), threads=args.threads)
            m = metrics_dict(confusion_matrix(test.y, pred, len(names)), names,
                             train_seconds=train_s, test_seconds=test_s)
            f1 = [m["per_class"][n]["f1"] for n in names]
            print(f"  {clf:4s} OA {100 * m['overall_accuracy']:6.2f}  mIoU {100 * m['mean_iou']:6.2f}  "
                  f"F1 {' '.join('-' if v is None else f'{100 * v:5.1f}' for v in f1)}  "
                  f"train {m['train_seconds']:6.2f}s  test {m['test_seconds']:5.2f}s", flush=True)


if __name__ == "__main__":
    main()
