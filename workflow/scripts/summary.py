"""Points per class per dataset and split, from the tiles' core points."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.datasets.summary import class_counts, write_summary  # noqa: E402

log = to_log(snakemake)  # noqa: F821
rows = []
for (name, split), folder in zip(snakemake.params.pairs, snakemake.input):  # noqa: F821
    rows.extend(class_counts(folder, name, split))
write_summary(rows, snakemake.output.csv, snakemake.output.md)  # noqa: F821
log.info("%d rows", len(rows))
