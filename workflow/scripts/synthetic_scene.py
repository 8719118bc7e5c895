"""Generate one synthetic demo dataset's raw files (LAS, PLY or SemanticKITTI frames)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.datasets import synthetic  # noqa: E402

log = to_log(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
out = Path(snakemake.output[0])  # noqa: F821
if p.part == "als":
    files = synthetic.generate_als(synthetic.AlsConfig(**p.options), p.seed, out)
elif p.part == "mls":
    files = synthetic.generate_mls(synthetic.MlsConfig(**p.options), p.seed, out)
else:
    files = synthetic.generate_frames(synthetic.FramesConfig(**p.options), p.seed, out,
                                      street=synthetic.MlsConfig(**p.street))
log.info("wrote %d files to %s", len(files), out)
