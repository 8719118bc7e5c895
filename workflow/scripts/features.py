"""Feature table of one tile for one neighbourhood spec (core points computed, buffer as neighbours)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.features.tiles import tile_feature_table  # noqa: E402
from pcss.io.parquet import read_parquet, write_feature_parquet  # noqa: E402

log = to_log(snakemake)  # noqa: F821
tile = read_parquet(snakemake.input.tile)  # noqa: F821
core = tile.column("core").to_numpy() if "core" in tile.column_names else None
total = int(core.astype(bool).sum()) if core is not None else tile.num_rows
with tqdm(total=total, desc=f"features {snakemake.wildcards.nbhd}", unit=" points",  # noqa: F821
          mininterval=5) as bar:
    table = tile_feature_table(tile, snakemake.wildcards.nbhd, snakemake.params.features,  # noqa: F821
                               threads=snakemake.threads, progress=bar.update)  # noqa: F821
write_feature_parquet(table, snakemake.output[0])  # noqa: F821
log.info("%s: %d rows, %d columns", snakemake.output[0], table.num_rows, table.num_columns)  # noqa: F821
