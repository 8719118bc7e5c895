"""The ground model of one split (height_above_ground): every tile's core points, one tile at a time."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.features.ground import GroundSettings, fit_ground_tiles  # noqa: E402
from pcss.io.tiles import tile_paths  # noqa: E402

log = to_log(snakemake)  # noqa: F821
tiles = tile_paths(snakemake.input.tiles)  # noqa: F821
with tqdm(total=len(tiles), desc="ground", unit=" tiles", mininterval=5) as bar:
    model = fit_ground_tiles(tiles, GroundSettings(**snakemake.params.settings), progress=bar.update)  # noqa: F821
model.save(snakemake.output[0])  # noqa: F821
log.info("%s: %d of %d cells ground, grid %s", snakemake.output[0], model.info["ground_cells"],  # noqa: F821
         model.info["cells"], model.info["grid"])
