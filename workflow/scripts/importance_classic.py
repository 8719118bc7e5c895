"""Feature importance of an experiment's forest at each support: impurity, and permutation on the
pooled test splits (read once for every support)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.classic.jobs import importance_cell  # noqa: E402
from pcss.features.sets import read_feature_manifest  # noqa: E402
from pcss.results.importance import write_importance  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
tests = [read_feature_manifest(m) for m in snakemake.input.manifests]  # noqa: F821
for model, out in zip(snakemake.input.models, snakemake.output):  # noqa: F821
    doc = importance_cell(model, tests, permutation=p.settings["permutation"],
                          n_repeats=p.settings["n_repeats"], sample_size=p.settings["sample_size"],
                          seed=p.seed, threads=snakemake.threads, splits=p.tests,  # noqa: F821
                          grounds=list(snakemake.input.grounds) or None)  # noqa: F821
    write_importance(out, doc)
    log.info("%s %s: impurity ranking %s", doc["run"]["dataset"], doc["run"]["variant"], doc["ranked_impurity"])
