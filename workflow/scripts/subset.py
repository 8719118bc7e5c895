"""One subset's per-point input tables for one split: a Parquet per tile and a manifest."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.selection.stage import materialise_split, resolved_from_dict  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
subset = resolved_from_dict(snakemake.wildcards.subset, p.subset)  # noqa: F821
manifest = materialise_split(
    subset, snakemake.input.features, snakemake.output[0], label=p.label,  # noqa: F821
    fill_undefined=p.fill_undefined, keep=p.keep,
    info={"dataset": p.dataset, "split": p.split, "neighbourhood": p.neighbourhood,
          "subsets_json": snakemake.input.subsets})  # noqa: F821
log.info("%s: %d tiles, %d points, columns %s", snakemake.output[0], len(manifest["tiles"]),  # noqa: F821
         manifest["points"], manifest["columns"])
