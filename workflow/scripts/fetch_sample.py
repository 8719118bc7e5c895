"""Fetch the missing files of one real sample (pinned to a commit, checked by its sha256)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.datasets.registry import load_dataset  # noqa: E402
from pcss.datasets.samples import fetch_sample  # noqa: E402
from pcss.errors import DownloadError  # noqa: E402

log = to_log(snakemake)  # noqa: F821
config, p = snakemake.config, snakemake.params  # noqa: F821
ds = load_dataset(p.dataset, p.dataset_dirs)
options = config.get("download") or {}
try:
    paths = fetch_sample(ds, mirror=config.get("mirror"), attempts=options.get("attempts", 5),
                         backoff_s=options.get("backoff_s", 2), timeout_s=options.get("timeout_s", 60))
except DownloadError as exc:
    message = f"sample {ds.name}: {exc}"
    log.error("%s", message)
    print(f"\n{message}\n", file=sys.__stderr__, flush=True)
    sys.exit(1)
log.info("%s: %s", ds.name, ", ".join(map(str, paths)))
