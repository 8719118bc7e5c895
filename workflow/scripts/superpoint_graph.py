"""A split's Superpoint Graph: its tiles' superpoints joined, their superedges and features."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.points.spg_jobs import build_graph  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
info = build_graph(p.tiles, list(snakemake.input), snakemake.output[0], **p.graph)  # noqa: F821
log.info("%s: %d points, %d superpoints, %d superedges (%s)", snakemake.output[0], info["points"],  # noqa: F821
         info["superpoints"], info["superedges"], p.graph["adjacency"])
