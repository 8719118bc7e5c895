"""Feature tables of one group of tiles for one neighbourhood spec (core points computed, buffer
as neighbours): a folder of <tile>.parquet that appears only once all of them are written.

Each table carries its completeness record (the tile, the spec, the features: pcss.features.sets),
written in the same atomic write as the data; the manifest and every reader check it.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.features.tiles import write_feature_part  # noqa: E402
from pcss.io.tiles import core_points  # noqa: E402

log = to_log(snakemake)  # noqa: F821
tiles = list(snakemake.input.tiles)  # noqa: F821
core = sum(core_points(t) for t in tiles)
nbhd = snakemake.wildcards.nbhd  # noqa: F821
with tqdm(total=core, desc=f"features {nbhd}, {len(tiles)} tile(s)", unit=" points",
          mininterval=5) as bar:
    write_feature_part(tiles, snakemake.output[0], nbhd, snakemake.params.features,  # noqa: F821
                       threads=snakemake.threads, progress=bar.update,  # noqa: F821
                       on_table=lambda path, table: log.info("%s: %d rows, %d columns", path,
                                                             table.num_rows, table.num_columns))
