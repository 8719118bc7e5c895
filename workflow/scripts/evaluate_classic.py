"""Evaluate one Chapter 2 model on one test split: metrics JSON and core-point predictions."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.classic.jobs import evaluate_cell  # noqa: E402
from pcss.features.sets import read_feature_manifest  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w = snakemake.wildcards  # noqa: F821
features, tiles = read_feature_manifest(snakemake.input.manifest)  # noqa: F821
doc = evaluate_cell(snakemake.input.model, features, tiles,  # noqa: F821
                    metrics_path=snakemake.output.metrics,  # noqa: F821
                    predictions_path=snakemake.output.predictions,  # noqa: F821
                    threads=snakemake.threads, split=w.split,  # noqa: F821
                    ground=(snakemake.input.ground or [None])[0])  # noqa: F821
oa = doc["overall_accuracy"]
log.info("%s/%s/%s/%s: OA %s on %d points, test %.2f s; dropped %s", w.experiment, w.split, w.scale,
         w.classifier, "n/a" if oa is None else f"{100 * oa:.2f}%", doc["points"],
         doc["test_seconds"], doc["dropped"])
