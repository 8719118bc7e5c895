"""The run keys every result document carries, neutral to the method family.

========== =========================================================== ====================
key        what                                                         e.g. (Chapter 2)
========== =========================================================== ====================
stage      the stage that made it                                       ``classic``
method     the method's id                                              ``rf``
method_label  how tables print the method                               ``RF``
variant    the setting the method ran at (support, subset, bands)       ``r1.5``
variant_label how tables print the variant                              ``R1.5``
dataset    registry name                                                ``autzen``
split      the split it was scored on (absent for training documents)  ``test``
setting    a comparison setting of the experiment (absent: its default) ``per_cloud``
setting_label how tables print the setting                              ``per-cloud z-score``
========== =========================================================== ====================

Stages may add their own keys beside these (``train_split``, ``neighbourhood``, ...); the report
reads only the neutral ones.
"""

from __future__ import annotations

from typing import Any, Mapping

KEYS = ("stage", "method", "method_label", "variant", "variant_label", "dataset", "split",
        "setting", "setting_label")
REQUIRED = ("stage", "method", "variant", "dataset")


def run_keys(stage: str, method: str, variant: str, dataset: str, split: str | None = None, *,
             method_label: str | None = None, variant_label: str | None = None,
             setting: str | None = None, setting_label: str | None = None,
             **extra: Any) -> dict[str, Any]:
    """The ``run`` object of a result document (labels default to the ids)."""
    run = {"stage": stage, "method": method, "method_label": method_label or method,
           "variant": variant, "variant_label": variant_label or variant, "dataset": dataset}
    if split is not None:
        run["split"] = split
    if setting is not None:
        run["setting"] = setting
        run["setting_label"] = setting_label or setting
    return {**run, **extra}


def run_of(document: Mapping[str, Any], where: str = "result document") -> dict[str, Any]:
    """A document's run keys; ValueError naming what is missing."""
    run = dict(document.get("run") or {})
    missing = [k for k in REQUIRED if run.get(k) is None]
    if missing:
        raise ValueError(f"{where}: run lacks key(s) {missing}: {run}")
    run.setdefault("method_label", run["method"])
    run.setdefault("variant_label", run["variant"])
    return run
