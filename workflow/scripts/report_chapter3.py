"""Chapter 3's tables and figures of one dataset, from its metrics, histories and figure frames."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.report.chapter3 import write_chapter3  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, p, i = snakemake.wildcards, snakemake.params, snakemake.input  # noqa: F821
written = write_chapter3(Path(snakemake.output[0]).parent, metrics=list(i.metrics),  # noqa: F821
                         histories=list(i.histories), frames=list(i.frames), layout=p.layout,
                         default_setting=p.default, dataset=w.dataset)
log.info("%s: %d files", w.dataset, len(written))
