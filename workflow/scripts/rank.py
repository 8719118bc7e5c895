"""Score the feature tables of a dataset's training split(s): scores.json and its record."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.selection.stage import score_feature_sets, write_scoring  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
rankings, info = score_feature_sets(
    list(snakemake.input.manifests), p.columns, p.scorers, label=p.label,  # noqa: F821
    ignore_class=p.ignore_class, threads=snakemake.threads,  # noqa: F821
    max_points=p.max_points, seed=p.seed)
info = {"dataset": snakemake.wildcards.dataset, "neighbourhood": snakemake.wildcards.nbhd, **info}  # noqa: F821
write_scoring(snakemake.output.scores, snakemake.output.scoring, rankings, info)  # noqa: F821
log.info("%s: %s on %d points", snakemake.output.scores, ",".join(rankings), info["read_points"])  # noqa: F821
