"""The manifest of one split's feature tables for one spec (in its part folders): which feature
table goes with which tile.

Every table's completeness record is checked against its tile first (pcss.features.sets): a table
left incomplete or stale (computed for another tile or spec, or before the tile was converted
again) stops the run here, naming it, rather than inside a classifier job.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.features.neighbourhoods import Neighbourhood  # noqa: E402
from pcss.features.sets import write_feature_manifest  # noqa: E402

log = to_log(snakemake)  # noqa: F821
spec = str(Neighbourhood.parse(snakemake.wildcards.nbhd))  # noqa: F821
tables = [p for part in snakemake.input for p in sorted(Path(part).glob("*.parquet"))  # noqa: F821
          if not p.name.startswith(".")]
manifest = write_feature_manifest(snakemake.params.tiles, tables, snakemake.output[0],  # noqa: F821
                                  spec=spec)
log.info("%d tiles", len(manifest["tiles"]))
