"""Train one Chapter 2 classifier at every support of one experiment and evaluate each model on
every test split: the models, their info JSON, the metrics and the core-point predictions."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.classic.jobs import train_and_evaluate  # noqa: E402
from pcss.features.sets import read_feature_manifest  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, p, i = snakemake.wildcards, snakemake.params, snakemake.input  # noqa: F821
data, classes = p.data, p.classes
train_and_evaluate(
    p.cells, read_feature_manifest(i.manifest),
    {split: read_feature_manifest(m) for split, m in zip(p.tests, i.tests)},
    w.classifier, p.classifier_params, classes["names"], threads=snakemake.threads,  # noqa: F821
    train_ground=(i.ground or [None])[0], test_grounds=dict(zip(p.tests, i.test_grounds)),
    sample=data["sample"], seed=data["seed"], feature_names=data["feature_names"],
    neighbourhood=data["neighbourhood"], las_codes=classes["las_codes"], ignore=classes["ignore"],
    normalisation=data["normalisation"], ground_settings=data["ground"],
    run={"dataset": classes["dataset"], "train_split": data["train_split"],
         "neighbourhood": data["neighbourhood"], "class_map": classes["class_map"],
         "setting": data["setting"], "setting_label": data["setting_label"]})
log.info("%s/%s: %d models, %d evaluations", w.experiment, w.classifier, len(p.cells),
         sum(len(c["tests"]) for c in p.cells))
