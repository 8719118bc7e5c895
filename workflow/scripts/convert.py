"""Convert one split of one dataset into canonical tiles (streaming, with progress in the log)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.datasets.convert import convert_split  # noqa: E402
from pcss.datasets.registry import load_dataset  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, p = snakemake.wildcards, snakemake.params  # noqa: F821
ds = load_dataset(w.dataset, p.dataset_dirs)
with tqdm(desc=f"convert {w.dataset}/{w.split}", unit=" points", mininterval=5) as bar:
    manifest = convert_split(ds, w.split, snakemake.output[0], p.class_map,  # noqa: F821
                             chunk_points=p.chunk_points, progress=bar.update)
log.info("%s/%s: %d tiles, %d points", w.dataset, w.split, len(manifest["tiles"]), manifest["points"])
