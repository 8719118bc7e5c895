"""Log set-up shared by the workflow scripts: everything (progress bars too) goes to the rule's log."""

import logging
import sys


def to_log(snakemake) -> logging.Logger:
    path = snakemake.log[0] if snakemake.log else None
    handlers = [logging.FileHandler(path, mode="w")] if path else [logging.StreamHandler()]
    logging.basicConfig(level=logging.INFO, handlers=handlers, force=True,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if path:
        sys.stderr = open(path, "a", buffering=1)  # tqdm writes to stderr
    return logging.getLogger(snakemake.rule)
