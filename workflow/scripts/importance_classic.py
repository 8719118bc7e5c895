"""Feature importance of one support's forest: impurity, and permutation on the test splits."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.classic.importance import write_importance_json  # noqa: E402
from pcss.classic.jobs import importance_cell  # noqa: E402
from pcss.features.sets import read_feature_manifest  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
tests = [read_feature_manifest(m) for m in snakemake.input.manifests]  # noqa: F821
doc = importance_cell(snakemake.input.model, tests, permutation=p.settings["permutation"],  # noqa: F821
                      n_repeats=p.settings["n_repeats"], sample_size=p.settings["sample_size"],
                      seed=p.seed, threads=snakemake.threads,  # noqa: F821
                      run={"test_areas": p.tests})
write_importance_json(snakemake.output[0], doc)  # noqa: F821
log.info("%s %s: impurity ranking %s", doc["dataset"], doc["scale"], doc["ranked_impurity"])
