"""Train one Superpoint Graph on one dataset's feature subset."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _log import to_log  # noqa: E402

from pcss.points.spg_jobs import train_spg  # noqa: E402

log = to_log(snakemake)  # noqa: F821
w, i, p = snakemake.wildcards, snakemake.input, snakemake.params  # noqa: F821
info = train_spg(list(i.graphs), list(i.train), snakemake.output.model, p.settings,  # noqa: F821
                 checkpoints=p.checkpoints, val_graph=i.get("val_graph"), val_dir=i.get("val"),
                 threads=snakemake.threads, dataset=w.dataset)  # noqa: F821
log.info("%s/%s/spg: %d parameters, %d epochs, %.1f s (%d training points, %d superpoints); best epoch %s "
         "(validation mIoU %s on the %s)", w.dataset, w.subset, info["parameters"], info["epochs_trained"],
         info["train_seconds"], info["train_points"], info["train_superpoints"], info["best_epoch"],
         info["best_val_miou"], info["validation"]["mode"])
