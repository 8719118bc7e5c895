"""Train one Chapter 2 model: one classifier on one support of one dataset's training split."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.classic.jobs import train_cell  # noqa: E402
from pcss.features.sets import read_feature_manifest  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, p = snakemake.wildcards, snakemake.params  # noqa: F821
features, tiles = read_feature_manifest(snakemake.input.manifest)  # noqa: F821
data = p.data
info = train_cell(features, tiles, w.scale, w.classifier, p.classifier_params, p.classes["names"],
                  model_path=snakemake.output.model, info_path=snakemake.output.info,  # noqa: F821
                  sample=data["sample"], seed=data["seed"], threads=snakemake.threads,  # noqa: F821
                  feature_names=data["feature_names"], neighbourhood=data["neighbourhood"],
                  las_codes=p.classes["las_codes"], ignore=p.classes["ignore"],
                  normalisation=data["normalisation"],
                  ground=(snakemake.input.ground or [None])[0], ground_settings=data["ground"],  # noqa: F821
                  run={"dataset": p.classes["dataset"], "train_split": data["train_split"],
                       "neighbourhood": data["neighbourhood"], "class_map": p.classes["class_map"],
                       "setting": data["setting"], "setting_label": data["setting_label"]})
log.info("%s/%s/%s: %d training points (%s), %.2f s; dropped %s", w.experiment, w.scale, w.classifier,
         info["train_points"], info["class_counts"], info["train_seconds"], info["dropped"])
