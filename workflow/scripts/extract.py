"""Verify one downloaded archive against its checksum, extract it into the dataset's raw folder."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from tqdm import tqdm  # noqa: E402

from pcss.datasets.download import ChecksumLock, archive, verify_file  # noqa: E402
from pcss.datasets.extract import extract  # noqa: E402
from pcss.datasets.registry import load_dataset  # noqa: E402
from pcss.errors import ArchiveError, DownloadError  # noqa: E402
from pcss.io.atomic import write_json  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w = snakemake.wildcards  # noqa: F821
# max_bytes, max_ratio of the run config; unset ones keep the library's defaults
limits = snakemake.config.get("extraction") or {}  # noqa: F821
path = Path(snakemake.input[0])  # noqa: F821
ds = load_dataset(w.dataset, snakemake.params.dataset_dirs)  # noqa: F821
item = archive(ds, w.archive)
dest = ds.root / item.extract_to
try:
    digest = verify_file(path, item.sha256, item.size, ChecksumLock(path.parent.parent / "checksums.lock"))
    with tqdm(desc=f"extract {item.name}", unit="B", unit_scale=True, mininterval=5) as bar:
        files = extract(path, dest, anchors=item.anchors, progress=bar.update, marker_dir=ds.root,
                        **limits)
except (ArchiveError, DownloadError) as exc:
    message = f"dataset {ds.name}: {exc}"
    log.error("%s", message)
    print(f"\n{message}\n", file=sys.__stderr__, flush=True)
    sys.exit(1)
write_json(snakemake.output[0], {"dataset": ds.name, "archive": item.name, "sha256": digest,  # noqa: F821
                                 "destination": str(dest), "files": files}, indent=1)
log.info("%s/%s: %d files into %s", ds.name, item.name, len(files), dest)
