"""Log set-up shared by the workflow scripts: everything (progress bars too) goes to the rule's log."""

import logging
import sys


def to_log(snakemake) -> logging.Logger:
    path = snakemake.log[0] if snakemake.log else None
    if path:
        # one stream for the log records and for stderr (tqdm's bars, warnings): two handles
        # on the file would each write at their own offset and overwrite each other's lines
        sys.stderr = open(path, "w", buffering=1)
    logging.basicConfig(level=logging.INFO, handlers=[logging.StreamHandler(sys.stderr)],
                        force=True, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    return logging.getLogger(snakemake.rule)
