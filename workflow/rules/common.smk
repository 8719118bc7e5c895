# Helpers shared by the workflow files: the run's datasets and splits, where their raw files are,
# and the path pattern of every stage's outputs (one place, so stages agree on each other's files).
import os

from pcss.workflow import checkpoint_folder, run_splits
from pcss.io.tiles import tile_parts
import pcss.datasets.download as acquisition
from pcss.datasets.registry import load_dataset
from pcss.datasets.samples import missing_files

RUN_SPLITS = run_splits(config)
RUN_DATASETS = sorted({name for name, _ in RUN_SPLITS})
SYNTHETIC = {"synthetic_als": "als", "synthetic_mls": "mls", "synthetic_frames": "frames"}
DATASET_DIRS = config["dataset_dirs"]
# The plans build every classifier and network once to check their options: in the main process.
# A cluster job loads this Snakefile again for a config already checked, and skips it (it would
# import scikit-learn and torch, seconds per job).
CHECK_BUILDS = not workflow.remote_exec
# The chains that end in the run's longest jobs go first whenever they are ready, so that the many
# short jobs fill the cores beside the trainings instead of holding them back to the end of the
# run: feature ranking -> subsets first (short, but a ranking job takes every core of a small
# machine, which it would not get once the trainings run), then RandLA-Net, then the range
# networks (measured on the demo, issue 25: ranking waited 230 s for the range trainings).
RANKING_PRIORITY = 20
POINTS_PRIORITY = 15
RANGE_PRIORITY = 10


def chain_priority(dataset):
    """A dataset's scene, conversion and feature jobs go with the chain they feed (a ranked
    dataset's, a range one's)."""
    if dataset in RANKING_PLANS:
        return RANKING_PRIORITY
    return RANGE_PRIORITY if dataset in RANGE.experiments else 0

# --- output paths: the wildcards name the parameters that made a file --------------------------
RAW = "results/raw/{dataset}"
TILES = "results/tiles/{dataset}/{split}"
TILE = f"{TILES}/{{tile}}.parquet"
SUMMARY = "results/summary/points_per_class"
FEATURES = "results/features/{dataset}/{split}/{nbhd}"
FEATURE_PART = f"{FEATURES}/part{{part}}"   # a folder of feature tables, <tile>.parquet each
FEATURE_MANIFEST = f"{FEATURES}/manifest.json"
# Chapter 2
GROUND = "results/ground/{dataset}/{split}.npz"               # a split's ground model
# {experiment}: the dataset, or <dataset>+<variant> for a comparison setting (pcss.classic.plan)
MODEL = "results/models/{experiment}/{scale}/{classifier}"      # + .pcssmodel (model), .json (info)
METRICS = "results/metrics/{experiment}/{split}/{scale}/{classifier}.json"
PREDICTIONS = "results/predictions/{experiment}/{split}/{scale}/{classifier}.parquet"
IMPORTANCE = "results/importance/{experiment}/{scale}.json"
CHOICE = "results/choice/{dataset}.json"       # which setting a dataset's thesis tables show
CHAPTER2 = "results/report/chapter2"
# Chapter 4, ranking and subsets
RANKING = "results/ranking/{dataset}/{nbhd}"
SUBSET = "results/subsets/{dataset}/{split}/{subset}"
# Chapter 3, range images. {projection}: h<rows>-w<width>-<angles|sensor>; {setting}:
# w<width>-m<segment>-<bands> (pcss.range.plan)
RANGE_IMAGES = "results/range/images/{dataset}/{split}/{nbhd}/{projection}/manifest.json"
RANGE_MODEL = "results/range/models/{dataset}/{setting}/{network}"   # + .safetensors, .json, .history.json
# + /<digest of the training settings> (pcss.workflow.checkpoint_folder): a changed setting trains afresh
RANGE_CHECKPOINTS = "results/range/checkpoints/{dataset}/{setting}/{network}"
RANGE_METRICS = "results/range/metrics/{dataset}/{split}/{setting}/{network}.json"
RANGE_FIGURE_FRAMES = "results/range/frames/{dataset}/{split}/{setting}/{network}.npz"
CHAPTER3 = "results/report/chapter3"
# Chapter 4, point networks (RandLA-Net per subset)
POINTS_MODEL = "results/points/models/{dataset}/{subset}/{network}"   # + .safetensors, .json, .history.json
POINTS_CHECKPOINTS = "results/points/checkpoints/{dataset}/{subset}/{network}"
POINTS_METRICS = "results/points/metrics/{dataset}/{split}/{subset}/{network}.json"
POINTS_RENDER = "results/points/renders/{dataset}/{split}/{subset}/{network}.npz"
# Superpoint Graph: a split's partition (a folder of superpoint tables per group of tiles, as the
# feature jobs') and its graph; the models, metrics and renders are POINTS_* with network spg
SUPERPOINTS = "results/superpoints/{dataset}/{split}"
SUPERPOINT_PART = f"{SUPERPOINTS}/part{{part}}"
SPG_GRAPH = f"{SUPERPOINTS}/graph.npz"
CHAPTER4 = "results/report/chapter4"

DEFAULT_TARGETS = [f"{SUMMARY}.csv", f"{SUMMARY}.md"]


def dataset(name):
    return load_dataset(name, DATASET_DIRS)


# The run's real samples with files missing (the Snakefile left them out of the run): what
# `snakemake samples` fetches.
MISSING_SAMPLE_FILES = {name: [str(p) for p in missing_files(dataset(name))] for name in RUN_SAMPLES}
MISSING_SAMPLE_FILES = {name: files for name, files in MISSING_SAMPLE_FILES.items() if files}


# Where downloads, checksums and extraction manifests go: <datasets_root>/<name>/... (validate_config
# exported PCSS_DATASETS_ROOT from datasets_root unless the environment set it).
DATASETS_ROOT = os.environ["PCSS_DATASETS_ROOT"]


def acquired(name, *parts):
    return os.path.join(DATASETS_ROOT, name, *parts)


def extraction_manifests(ds):
    """One manifest per archive of the registry entry: the outputs of rule extract."""
    return [acquired(ds.name, "extracted", f"{a.name}.json") for a in acquisition.archives(ds)]


def raw_inputs(wildcards):
    """What a split's conversion waits for.

    - synthetic datasets: their generated folder;
    - datasets the workflow fetched before: their extraction manifests (the same input as on
      the first run, so nothing reruns);
    - raw files already present (datasets_root pointing at data a user has): those files, and
      nothing is downloaded;
    - otherwise the extraction manifests, so download and extract run first;
    - entries with no archives: the split's files, as before (Snakemake names a missing one).
    """
    if wildcards.dataset in SYNTHETIC:
        return RAW.format(dataset=wildcards.dataset)
    ds = dataset(wildcards.dataset)
    manifests = extraction_manifests(ds)
    if manifests and all(os.path.exists(m) for m in manifests):
        return manifests
    present = acquisition.raw_files(ds, wildcards.split)
    if present is not None:
        return [str(p) for p in present]
    if manifests:
        return manifests
    return [str(p) for p in ds.split_files(wildcards.split, must_exist=False)]


def class_map_name(name):
    return config["datasets"][name].get("class_map")


def split_tile_parts(dataset, split):
    """A split's tiles in feature jobs (``pcss.io.tiles.tile_parts``; known once its conversion
    has run): the tile ids of part 0, 1, ..."""
    tiles_dir = checkpoints.convert.get(dataset=dataset, split=split).output[0]
    return tile_parts(tiles_dir, config["feature_job_points"])


def feature_parts(dataset, split, nbhd):
    """The folders of feature tables of every tile of a split for one spec."""
    return [FEATURE_PART.format(dataset=dataset, split=split, nbhd=nbhd, part=i)
            for i in range(len(split_tile_parts(dataset, split)))]


def part_tiles(wildcards):
    """The tile ids of one feature job (part ``wildcards.part`` of its split)."""
    parts = split_tile_parts(wildcards.dataset, wildcards.split)
    index = int(wildcards.part)
    if index >= len(parts):
        raise ValueError(f"{FEATURE_PART.format(**wildcards)}: the split has {len(parts)} "
                            f"feature part(s) of at least {config['feature_job_points']} points")
    return parts[index]
