# Helpers shared by the workflow files: the datasets and splits of a run, and where their raw files are.
from pathlib import Path

from pcss.config import run_splits
from pcss.datasets.registry import load_dataset

RUN_SPLITS = run_splits(config)
RUN_DATASETS = sorted({name for name, _ in RUN_SPLITS})
SYNTHETIC = {"synthetic_als": "als", "synthetic_mls": "mls", "synthetic_frames": "frames"}


def dataset(name):
    return load_dataset(name, config["registry"])


def raw_inputs(wildcards):
    """A synthetic dataset's generated folder, or a real dataset's raw files for the split."""
    if wildcards.dataset in SYNTHETIC:
        return f"results/raw/{wildcards.dataset}"
    return [str(p) for p in dataset(wildcards.dataset).split_files(wildcards.split, must_exist=False)]


def class_map_name(name):
    return config["datasets"][name].get("class_map")
