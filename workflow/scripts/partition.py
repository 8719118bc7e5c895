"""Superpoint tables of one group of tiles (core points partitioned, the buffer as neighbours for
the geometric features): a folder of <tile>.parquet that appears only once all of them are written."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.io.canonical import metadata  # noqa: E402
from pcss.points.partition import PartitionConfig, write_superpoint_part  # noqa: E402

log = to_log(snakemake)  # noqa: F821
config = PartitionConfig.from_dict(snakemake.params.partition)  # noqa: F821
tiles = list(snakemake.input.tiles)  # noqa: F821
log.info("partition of %d tile(s), reg_strength %g", len(tiles), config.cut_pursuit.reg_strength)
write_superpoint_part(tiles, snakemake.output[0], config, threads=snakemake.threads,  # noqa: F821
                      on_table=lambda path, table: log.info("%s: %d rows, %s superpoints", path, table.num_rows,
                                                            metadata(table).get("superpoints")))
