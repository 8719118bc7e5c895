"""Select features from a ranking and resolve the subsets: selection.json and subsets.json."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.selection import load_subsets_config  # noqa: E402
from pcss.selection.stage import select_from_files, write_chosen  # noqa: E402

log = to_log(snakemake)  # noqa: F821
config = load_subsets_config(snakemake.input.config)  # noqa: F821
chosen = select_from_files(config, snakemake.input.scores, snakemake.input.scoring)  # noqa: F821
write_chosen(snakemake.output.selection, snakemake.output.subsets, config, chosen)  # noqa: F821
for method, selection in chosen.selections.items():
    log.info("%s: %s", method, ", ".join(selection.selected))
for name, subset in chosen.subsets.items():
    log.info("%s: %s", name, ", ".join(subset.columns))
