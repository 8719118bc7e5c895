# Helpers of the Chapter 4 point-network stage (workflow/rules/points.smk): the run's one plan
# and the input functions of its jobs. Kept apart from the stage's jobs, as the linter asks.
import re

from pcss.points.plan import SPG, PointsPlan


# The one plan of the stage; the subsets and splits it trains on are the ranking stage's.
POINTS = PointsPlan(config, "the workflow config", rankings=RANKING_PLANS)
POINTS_NONE = "(?!x)x"   # a wildcard constraint nothing matches (no experiment in the config)
POINTS_DATASET = "|".join(map(re.escape, POINTS.experiments)) or POINTS_NONE
# RandLA-Net's rules train and score every network but Superpoint Graph, which has its own
POINTS_NETWORK = "|".join(map(re.escape, [n for n in POINTS.networks if n != SPG])) or POINTS_NONE
SPG_DATASET = "|".join(map(re.escape, sorted({d for d, _ in POINTS.graph_splits()}))) or POINTS_NONE
POINTS_THREADS = POINTS.section.get("threads", 1)


def points_train_inputs(wildcards):
    """The subset's training split(s), and its validation split where the experiment names one."""
    exp = POINTS.experiments[wildcards.dataset]

    def split_dir(split):
        return SUBSET.format(dataset=exp.dataset, split=split, subset=wildcards.subset)

    return {"train": [split_dir(s) for s in exp.train], **({"val": split_dir(exp.val)} if exp.val else {})}


def points_report_inputs(wildcards):
    """Every metrics document and render of one dataset (the same order)."""
    exp = POINTS.experiments[wildcards.dataset]
    cells = [(s, n) for s in exp.subsets for n in POINTS.networks]
    return {
        "metrics": [POINTS_METRICS.format(dataset=exp.dataset, split=exp.test, subset=s, network=n) for s, n in cells],
        "renders": [POINTS_RENDER.format(dataset=exp.dataset, split=exp.test, subset=s, network=n) for s, n in cells],
    }


def spg_train_inputs(wildcards):
    """The subset's training split(s) and their graphs, and the validation split's where named."""
    exp = POINTS.experiments[wildcards.dataset]

    def pair(split):
        return (SUBSET.format(dataset=exp.dataset, split=split, subset=wildcards.subset),
                SPG_GRAPH.format(dataset=exp.dataset, split=split))

    inputs = {"train": [pair(s)[0] for s in exp.train], "graphs": [pair(s)[1] for s in exp.train]}
    if exp.val:
        inputs["val"], inputs["val_graph"] = pair(exp.val)
    return inputs


def superpoint_parts(wildcards):
    """The folders of superpoint tables of every tile of a split (the feature jobs' groups)."""
    parts = split_tile_parts(wildcards.dataset, wildcards.split)
    return [SUPERPOINT_PART.format(dataset=wildcards.dataset, split=wildcards.split, part=i) for i in range(len(parts))]
