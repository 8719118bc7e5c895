"""The Chapter 2 tables (CSV, Markdown, LaTeX) and figures (PNG, SVG) of one dataset, or those over
every dataset (Table 2.9): one job, each item from its own inputs."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.features.sets import read_feature_manifest  # noqa: E402
from pcss.report.chapter2 import TABLE_KINDS, ReportItem, item_figure, item_table  # noqa: E402
from pcss.results.choice import read_choice  # noqa: E402
from pcss.results.importance import read_importance  # noqa: E402
from pcss.results.metrics import read_metrics  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
for n, entry in enumerate(p.report_items, 1):
    item, inp = ReportItem(**entry["item"]), entry["inputs"]
    metrics = [read_metrics(m) for m in inp.get("metrics", [])]
    choices = [read_choice(c) for c in inp.get("choices", [])]
    if item.kind in TABLE_KINDS:
        from pcss.report.tables import write_table

        title, df = item_table(item, metrics, p.sections, choices=choices)
        written = write_table(df, Path(entry["prefix"]), title)
    else:
        from pcss.report.figures import write_figure

        importances = [read_importance(f) for f in inp.get("importances", [])]
        tiles = read_feature_manifest(inp["manifest"])[1] if "manifest" in inp else []
        fig = item_figure(item, metrics=metrics, importances=importances,
                          predictions=list(inp.get("predictions", [])), tiles=tiles,
                          max_points=p.max_points, seed=p.seed, choices=choices)
        written = write_figure(fig, Path(entry["prefix"]))
    log.info("%s (%d of %d): %s", item.stem, n, len(p.report_items), ", ".join(map(str, written)))
