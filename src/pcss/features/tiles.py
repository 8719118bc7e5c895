"""Features of a cloud tile: computed for its core points, using the buffer as neighbours.

The result is row-aligned with the tile (same rows, same order). Buffer rows are not computed
(their own neighbourhoods are cut off by the tile's edge): their features are NaN and their
neighbour count is -1, which no computed point can have, so "undefined because too few
neighbours" (count ≥ 0, NaN) stays distinguishable from "not computed here".

The table carries its completeness record (``pcss.features.sets``: the tile it was computed
from, the spec, the features), which every reader checks against the tile it is paired with.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from pcss.errors import ConfigError
from pcss.features.compute import feature_table
from pcss.features.neighbourhoods import Neighbourhood
from pcss.features.sets import completeness_record, with_record
from pcss.io import canonical
from pcss.io.tiles import core_mask

NOT_COMPUTED = -1


def check_buffer(spec: Neighbourhood | str, buffer: float, where: str = "") -> None:
    """A tile buffer must hold every neighbour a core point can have."""
    spec = Neighbourhood.parse(spec)
    # For a min-count spec (m30-d0.5) the neighbourhood grows past d where d holds fewer than
    # m points; such growth at a tile edge can reach beyond the buffer: documented, not checked.
    reach = spec.distance
    if reach > buffer:
        raise ConfigError(f"{where}neighbourhood {spec} reaches {reach:g} m but the tiles' buffer is "
                          f"{buffer:g} m: results at tile edges would differ from the whole cloud's; "
                          f"raise tiling.buffer in the dataset's registry entry")


def tile_feature_table(tile: pa.Table, spec: Neighbourhood | str, features=None,
                       threads: int | None = None, progress=None, tile_file=None) -> pa.Table:
    """The feature table of one tile (see module docstring); ``progress`` as in
    ``compute_features`` (counts core points); ``tile_file``: the tile's path (or name), for
    the completeness record."""
    core = core_mask(tile)
    computed = feature_table(tile, spec, features, threads, query_mask=core, progress=progress)
    meta = canonical.metadata(computed)
    record = completeness_record(tile, tile_file, str(Neighbourhood.parse(spec)), meta.get("features") or [],
                                 computed.column_names)
    if core.all():
        return with_record(computed, record)
    columns = {}
    for name in computed.column_names:
        values = computed.column(name).to_numpy()
        fill = NOT_COMPUTED if values.dtype.kind in "iu" else np.nan
        full = np.full(tile.num_rows, fill, dtype=values.dtype)
        full[core] = values
        columns[name] = pa.array(full)
    return with_record(canonical.with_metadata(pa.table(columns), {**meta, "not_computed_count": NOT_COMPUTED}),
                       record)
