"""Fetch one archive of one dataset (resumable, verified); on failure say which dataset and why."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.datasets.download import ChecksumLock, archive, fetch_archive, verification  # noqa: E402
from pcss.datasets.registry import load_dataset  # noqa: E402
from pcss.errors import DownloadError  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, config = snakemake.wildcards, snakemake.config  # noqa: F821
target = Path(snakemake.output[0])  # noqa: F821
ds = load_dataset(w.dataset, snakemake.params.dataset_dirs)  # noqa: F821
item = archive(ds, w.archive)
options = config.get("download") or {}
try:
    digest = fetch_archive(ds, item, target,
                           lock=ChecksumLock(target.parent.parent / "checksums.lock"),
                           mirror=config.get("mirror"), attempts=options.get("attempts", 5),
                           backoff_s=options.get("backoff_s", 2), timeout_s=options.get("timeout_s", 60))
except DownloadError as exc:
    # The console shows the job's own stderr; the log gets it too.
    log.error("%s", exc)
    print(f"\n{exc}\n", file=sys.__stderr__, flush=True)
    sys.exit(1)
log.info("%s/%s: %d bytes, sha256 %s, %s", w.dataset, w.archive, target.stat().st_size, digest,
         verification(item.sha256))
