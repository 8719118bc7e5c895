"""Score one Superpoint Graph on every point of its subset's test split (each point takes its
superpoint's class), the partition's oracle OA beside."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.points.spg_jobs import evaluate_spg  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, i, o = snakemake.wildcards, snakemake.input, snakemake.output  # noqa: F821
doc = evaluate_spg(i.model, i.graph, i.test, o.metrics, o.render, split=w.split, dataset=w.dataset,
                   seed=snakemake.params.seed, threads=snakemake.threads)  # noqa: F821
log.info("%s/%s/%s/spg: mIoU %.3f, OA %.3f over %d points (oracle OA %.3f, %d superpoints)", w.dataset, w.split,
         w.subset, doc["mean_iou"] or 0.0, doc["overall_accuracy"] or 0.0, doc["points"],
         doc["test_pass"]["oracle_oa"], doc["test_pass"]["superpoints"])
