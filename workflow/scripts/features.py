"""Feature table of one tile for one neighbourhood spec (core points computed, buffer as neighbours).

The table carries its completeness record (the tile, the spec, the features: pcss.features.sets),
written in the same atomic write as the data; the manifest and every reader check it.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.features.tiles import core_mask, tile_feature_table  # noqa: E402
from pcss.io.parquet import read_parquet, write_feature_parquet  # noqa: E402

log = to_log(snakemake)  # noqa: F821
tile = read_parquet(snakemake.input.tile)  # noqa: F821
nbhd = snakemake.wildcards.nbhd  # noqa: F821
with tqdm(total=int(core_mask(tile).sum()), desc=f"features {nbhd}", unit=" points",
          mininterval=5) as bar:
    table = tile_feature_table(tile, nbhd, snakemake.params.features,  # noqa: F821
                               threads=snakemake.threads, progress=bar.update,  # noqa: F821
                               tile_file=snakemake.input.tile)  # noqa: F821
write_feature_parquet(table, snakemake.output[0])  # noqa: F821
log.info("%s: %d rows, %d columns", snakemake.output[0], table.num_rows, table.num_columns)  # noqa: F821
