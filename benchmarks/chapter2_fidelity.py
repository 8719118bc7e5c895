"""Chapter 2 on real clouds across scan parts: OA per classifier x support, for each
normalisation and height setting (a measurement, run by hand; the tables of issue 13's note).

    .venv/bin/python benchmarks/chapter2_fidelity.py --dataset autzen [--normalisation M]
        [--height absolute|above_ground] [--classifiers lda,rf] [--sample N] [--threads 2]

Datasets (each side's features are computed from that side's points alone, as the workflow's
split tables are, and each side gets its own ground model and its own per-cloud statistics):

- ``autzen``: the registry split (train x < 636700 ft, test x >= 636700 ft), x 0.3048 to metres;
- ``oakland_gap``: the shared oakland_part3_an cut across y at its median with a 10 m gap
  (train north, test south; no neighbourhood of R3 reaches across), three classes;
- ``synthetic``: the demo's synthetic ALS block (train, test_area1, test_area2: terrain rising
  along x, so test_area2's ground lies above all of the training part's).

Prints one line per (test side, support, classifier): OA, mIoU, per-class F1.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa

from pcss.classic import ORDER, build_classifier, fit_model, point_set, predict, training_set
from pcss.classic.data import CHAPTER2_FEATURES
from pcss.classic.normalise import MODES, normalise
from pcss.datasets.convert import apply_class_map
from pcss.datasets.registry import load_dataset
from pcss.features import Neighbourhood, compute_features
from pcss.features.ground import GroundSettings, fit_ground
from pcss.io import read
from pcss.results.metrics import confusion_matrix, metrics_dict

GAP = 10.0   # metres between Oakland's two sides


def _classes(ds, label):
    return apply_class_map(label, ds.class_map())


def _sides(name: str, data: Path):
    """{side: (xyz in metres, classes)} and the registry entry of the class map."""
    if name == "autzen":
        ds = load_dataset("autzen")
        cloud = read(data / "als" / "autzen_class.las")
        xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"]) * ds.to_metres
        cls = _classes(ds, cloud.column("label").to_numpy())
        west = cloud.column("x").to_numpy() < ds.parts("test")[0].region["xmin"]
        return ds, {"train": (xyz[west], cls[west]), "test": (xyz[~west], cls[~west])}
    if name == "oakland_gap":
        ds = load_dataset("oakland_sample")
        cloud = read(data / "mls" / "oakland_part3_an.xyz_label_conf")
        xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])
        cls = _classes(ds, cloud.column("label").to_numpy())
        cut = float(np.median(xyz[:, 1]))
        north, south = xyz[:, 1] >= cut + GAP / 2, xyz[:, 1] < cut - GAP / 2
        return ds, {"train": (xyz[north], cls[north]), "test": (xyz[south], cls[south])}
    if name == "synthetic":
        from pcss.datasets import synthetic

        ds = load_dataset("synthetic_als")
        out = Path(tempfile.mkdtemp())
        synthetic.generate_als(synthetic.AlsConfig(), 42, out)
        sides = {}
        for side in ("train", "test_area1", "test_area2"):
            cloud = read(out / f"{side}.las")
            xyz = np.column_stack([cloud.column(c).to_numpy() for c in "xyz"])
            sides[side] = (xyz, _classes(ds, cloud.column("label").to_numpy()))
        return ds, sides
    raise SystemExit(f"unknown dataset {name}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", default="autzen", choices=["autzen", "oakland_gap", "synthetic"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sample", type=int, default=None, help="training sample size (default: all)")
    ap.add_argument("--spec", default="r0.5-1-1.5-2-3")
    ap.add_argument("--classifiers", default=",".join(ORDER))
    ap.add_argument("--normalisation", default="train", choices=MODES)
    ap.add_argument("--height", default="absolute", choices=["absolute", "above_ground"])
    ap.add_argument("--max-window", type=float, default=33.0, help="ground model's widest window (m)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore")   # MLP / LR convergence notes; the numbers are what count
    data = Path(os.environ.get("PCSS_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
    ds, sides = _sides(args.dataset, data)
    names = list(ds.class_map().names)
    wanted = [("height_above_ground" if n == "height" and args.height == "above_ground" else n)
              for n in CHAPTER2_FEATURES]
    tables = {}
    for side, (xyz, cls) in sides.items():
        ground = fit_ground(xyz, GroundSettings(max_window=args.max_window))
        feats = compute_features(xyz, args.spec, list(CHAPTER2_FEATURES), threads=args.threads)
        feats["height_above_ground"] = ground.height_above(xyz)
        tables[side] = (pa.table(feats), pa.table({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                                   "class": cls}))
    print(f"{args.dataset}: {', '.join(f'{s} {len(v[0])}' for s, v in sides.items())} points; "
          f"normalisation {args.normalisation}, height {args.height}", flush=True)
    for scale in Neighbourhood.parse(args.spec).scales:
        f, t = tables["train"]
        train = training_set([f], [t], scale, size=args.sample, seed=0, feature_names=wanted)
        for side in (s for s in tables if s != "train"):
            test = point_set([tables[side][0]], [tables[side][1]], scale, wanted)
            for clf in args.classifiers.split(","):
                if len(test) < 10 or len(train) < 10:
                    print(f"{side} {scale} {clf:4s} skipped: {len(test)} test points")
                    continue
                model = build_classifier(clf, threads=args.threads, seed=0)
                mode = args.normalisation
                fit_model(model, normalise(train.X, mode, train.stats), train.y, threads=args.threads)
                pred, _ = predict(model, normalise(test.X, mode, test.stats), threads=args.threads)
                m = metrics_dict(confusion_matrix(test.y, pred, len(names)), names)
                f1 = [m["per_class"][n]["f1"] for n in names]
                print(f"{side} {scale} {clf:4s} OA {100 * m['overall_accuracy']:6.2f}  "
                      f"mIoU {100 * m['mean_iou']:6.2f}  F1 "
                      f"{' '.join('-' if v is None else f'{100 * v:5.1f}' for v in f1)}", flush=True)


if __name__ == "__main__":
    main()
