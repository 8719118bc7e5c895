"""One bar chart of one scorer's ranking (thesis Figures 4.2-4.4), PNG and SVG."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.report.ranking_figures import write_ranking_figures  # noqa: E402
from pcss.results.ranking import read_scores, read_selections  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w = snakemake.wildcards  # noqa: F821
scores = read_scores(snakemake.input.scores)  # noqa: F821
selections = read_selections(snakemake.input.selection)  # noqa: F821
written = write_ranking_figures({w.method: scores[w.method]}, selections,
                                Path(snakemake.output.png).parent, w.dataset,  # noqa: F821
                                suffix=snakemake.params.suffix, formats=("png", "svg"))  # noqa: F821
log.info("wrote %s", ", ".join(map(str, written)))
