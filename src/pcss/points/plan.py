"""The Chapter 4 point-network grid of a run config (key ``points``): checks, settings, jobs.

The built-in ``points`` schema describes the section and fills its defaults; ``PointsPlan`` then
checks what a schema cannot, each message naming the key:

- each experiment's dataset is ranked by the run (``ranking/datasets``), its subsets are names of
  that dataset's subsets file, and its training and test splits are among the splits the
  ranking stage materialises (the test split never trains);
- one sampling ratio per network layer (``networks/randlanet/dims``), and a patch large enough
  for the last layer to hold k points; the training settings build a ``pcss.train.TrainConfig``.

One model per (dataset, subset) ("model training per subset", thesis section 4.5), scored on
the points of the test split. ``PointsPlan`` knows no paths and nothing of Snakemake.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pcss.errors import ConfigError
from pcss.points.sampling_config import SamplingConfig
from pcss.schema import fill_defaults, load_schema, validated
from pcss.train import TrainConfig

LAYOUTS = ("toronto3d", "sztaki_citymls", "paris_carla3d")
SPG = "spg"
# Superpoint Graph's training (the reference's learning/main.py, Semantic3D; the thesis's 500
# epochs of 1 iteration at 0.01): the config's networks/spg/training replaces keys of it.
SPG_TRAINING = {"epochs": 500, "steps_per_epoch": 1, "optimizer": "adam", "lr": 0.01, "lr_decay": 0.7,
                "lr_steps": [350, 400, 450], "grad_clip_value": 1.0}
DEFAULT_LAYOUT = "toronto3d"


@dataclass(frozen=True)
class PointsExperiment:
    dataset: str
    train: tuple[str, ...]
    val: str | None
    val_fraction: float
    val_buffer: float
    test: str
    subsets: tuple[str, ...]
    neighbourhood: str
    report: str | None


class PointsPlan:
    """``rankings``: the ranking stage's plan per dataset (``pcss.selection.stage.ranking_plans``,
    which the workflow builds anyway): each has ``subset_names``, ``materialise``,
    ``neighbourhood`` and ``subsets_file``. Passed in, so that this stage imports no other."""

    def __init__(self, config: Mapping[str, Any], where: str = "config",
                 rankings: Mapping[str, Any] | None = None):
        section = validated("points", config["points"], f"{where} (points)") if config.get("points") else None
        self.where = where
        self.section: dict[str, Any] = section or {}
        self.experiments: dict[str, PointsExperiment] = {}
        self.networks: dict[str, dict[str, Any]] = {}
        if not section:
            return
        self.networks = {name: dict(opts or {}) for name, opts in section["networks"].items()}
        self.sampling = self._sampling(section["sampling"])
        self.train_config = self._train_config({"seed": config.get("seed", 0), **section["training"],
                                                "batch_size": section["batch_size"]})
        self.spg_train_config = None
        if SPG in self.networks:
            spg = self.networks[SPG]
            self.spg_train_config = self._train_config({**SPG_TRAINING, "seed": config.get("seed", 0),
                                                        **spg["training"], "batch_size": spg["batch_size"]},
                                                       f"networks/{SPG}/training")
        for name, exp in section["experiments"].items():
            self.experiments[name] = self._experiment(name, exp, rankings or {})

    def _err(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self.where}: points/{key}: {message}")

    def _sampling(self, sampling: Mapping[str, Any]) -> SamplingConfig:
        cfg = SamplingConfig.from_dict(sampling)
        dims = self.networks.get("randlanet", {}).get("dims", [])
        if dims and len(dims) != len(cfg.ratios):
            raise self._err("sampling/ratios", f"{len(cfg.ratios)} ratios for {len(dims)} layers "
                                               f"(networks/randlanet/dims {dims}): one ratio per layer")
        if cfg.num_points < cfg.min_points():
            raise self._err("sampling/num_points", f"{cfg.num_points} points per sample leave fewer than k = "
                                                   f"{cfg.k} at the last layer; at least {cfg.min_points()}")
        return cfg

    def _train_config(self, training: Mapping[str, Any], key: str = "training") -> TrainConfig:
        try:
            return TrainConfig.from_dict(training)
        except (ConfigError, TypeError, ValueError) as exc:
            raise self._err(key, str(exc)) from None

    def _experiment(self, name: str, exp: Mapping[str, Any], rankings) -> PointsExperiment:
        key = f"experiments/{name}"
        exp = fill_defaults(load_schema("points")["properties"]["experiments"]["additionalProperties"], exp)
        if name not in rankings:
            raise self._err(key, f"{name!r} is not ranked by the run (ranking/datasets: {sorted(rankings)}): "
                                 "its subsets come from the ranking stage")
        ranking = rankings[name]
        unknown = [s for s in exp["subsets"] if s not in ranking.subset_names]
        if unknown:
            raise self._err(f"{key}/subsets", f"{unknown} are not subsets of {ranking.subsets_file} "
                                              f"(has {list(ranking.subset_names)})")
        for split in [*exp["train"], *([exp["val"]] if exp["val"] else []), exp["test"]]:
            if split not in ranking.materialise:
                raise self._err(key, f"split {split!r} is not materialised by ranking/datasets/{name} "
                                     f"(materialise: {list(ranking.materialise)})")
        if exp["test"] in exp["train"] or exp["val"] == exp["test"]:
            raise self._err(key, f"the test split {exp['test']!r} may neither train nor validate")
        if exp["val"] in exp["train"]:
            raise self._err(f"{key}/val", f"the validation split {exp['val']!r} also trains")
        report = exp.get("report") or (name if name in LAYOUTS else DEFAULT_LAYOUT)
        return PointsExperiment(dataset=name, train=tuple(exp["train"]), val=exp["val"],
                                val_fraction=exp["val_fraction"], val_buffer=exp["val_buffer"], test=exp["test"],
                                subsets=tuple(exp["subsets"]), neighbourhood=ranking.neighbourhood,
                                report=None if report == "none" else report)

    # ------------------------------------------------------------------ jobs
    def train_cells(self) -> list[tuple[str, str, str]]:
        """Every (dataset, subset, network) that is trained."""
        return [(e.dataset, s, n) for e in self.experiments.values() for s in e.subsets for n in self.networks]

    def evaluate_cells(self) -> list[tuple[str, str, str, str]]:
        return [(e.dataset, e.test, s, n) for e in self.experiments.values() for s in e.subsets for n in self.networks]

    def report_cells(self) -> list[tuple[str, str]]:
        return [(e.dataset, e.report) for e in self.experiments.values() if e.report]

    def graph_splits(self) -> list[tuple[str, str]]:
        """Every (dataset, split) Superpoint Graph partitions: its experiments' training,
        validation and test splits."""
        if SPG not in self.networks:
            return []
        return sorted({(e.dataset, s) for e in self.experiments.values()
                       for s in (*e.train, *([e.val] if e.val else []), e.test)})

    def partition_settings(self) -> dict[str, Any]:
        """The partition's settings (pcss.points.partition.PartitionConfig.from_dict's keys)."""
        return dict(self.networks[SPG]["partition"])

    def graph_settings(self) -> dict[str, Any]:
        """The graph's: the adjacency of superpoints, on the points voxelised and linked as the partition's."""
        spg = self.networks[SPG]
        return {"adjacency": spg["adjacency"], "voxel": spg["partition"]["voxel"], "k": spg["partition"]["k_adjacency"]}

    def train_params(self, dataset: str, subset: str, network: str) -> dict[str, Any]:
        """What one training job depends on (and nothing else, so a change reruns only it)."""
        if network == SPG:
            return self._spg_params(dataset, subset)
        exp, sec = self.experiments[dataset], self.section
        return {"network": network, "network_options": dict(self.networks[network]), "subset": subset,
                "subset_label": subset_label(subset), "neighbourhood": exp.neighbourhood,
                "sampling": self.sampling.to_dict(), "training": self.train_config.to_dict(),
                "class_weights": sec["class_weights"], "class_weight_eps": sec["class_weight_eps"],
                "val_fraction": exp.val_fraction, "val_buffer": exp.val_buffer,
                "seed": self.train_config.seed}


    def _spg_params(self, dataset: str, subset: str) -> dict[str, Any]:
        exp, spg = self.experiments[dataset], self.networks[SPG]
        return {"network": SPG, "network_options": {"iterations": spg["iterations"]}, "subset": subset,
                "subset_label": subset_label(subset), "neighbourhood": exp.neighbourhood,
                "partition": self.partition_settings(), "adjacency": spg["adjacency"],
                "sampling": dict(spg["sampling"]), "training": self.spg_train_config.to_dict(),
                "class_weights": spg["class_weights"], "class_weight_eps": self.section["class_weight_eps"],
                "val_fraction": exp.val_fraction, "val_buffer": exp.val_buffer, "seed": self.spg_train_config.seed}


def subset_label(name: str) -> str:
    """How the thesis prints a subset: T1 -> T_1, P10 -> P_10; other names as they are."""
    head = name.rstrip("0123456789")
    return f"{head}_{name[len(head):]}" if head and head != name else name
