"""The ranking/subset config of one dataset, loaded and checked: a built-in one by name
(``pcss/data/subsets/<name>.yaml``) or a user's file by path.

Schema: the built-in ``subsets`` schema. Beyond the schema, every subset term and every
scorer setting is checked here, so a typo fails at load time with the key's path, not in a job.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from pcss.datasets.registry import check_name
from pcss.errors import ConfigError
from pcss.features.columns import column, scale_of
from pcss.io.inputs import input_file
from pcss.schema import builtin, load_schema, read_yaml, validate_against

BUILTIN_SUBSETS = builtin("subsets")

# Chapter 4's feature space: eqs. 4.5-4.13 on the 100 nearest points within 0.5 m (4.4.6).
CHAPTER4_NEIGHBOURHOOD = "k100-d0.5"
CHAPTER4_FEATURES = ("linearity", "planarity", "sphericity", "omnivariance", "anisotropy",
                     "eigenentropy", "surface_variation", "verticality", "height_difference")
DEFAULT_GROUPS = {"xyz": ("x", "y", "z"), "rgb": ("red", "green", "blue")}
DEFAULT_SCORERS = ("ig", "chi2", "relieff")
GEOMETRIC = "geometric"


@dataclass(frozen=True)
class SubsetsConfig:
    dataset: str
    subsets: dict[str, tuple[str, ...]]
    features: tuple[str, ...] = CHAPTER4_FEATURES
    neighbourhood: str = CHAPTER4_NEIGHBOURHOOD
    column_suffix: str = "k100"
    label: str = "class"
    ignore_class: int | None = -1
    groups: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(DEFAULT_GROUPS))
    scorers: dict[str, dict[str, Any]] = field(default_factory=lambda: {m: {} for m in DEFAULT_SCORERS})
    selection: dict[str, dict[str, Any]] = field(default_factory=dict)
    thesis: dict[str, dict[str, Any]] = field(default_factory=dict)
    description: str = ""
    source: str = "<in memory>"

    def column_of(self, feature: str) -> str:
        """Feature-table column of a bare feature name (planarity -> planarity_k100)."""
        return column(feature, self.column_suffix)

    @property
    def feature_columns(self) -> tuple[str, ...]:
        return tuple(self.column_of(f) for f in self.features)

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(self.scorers)


def column_suffix_of(neighbourhood: str, where: str) -> str:
    """k100-d0.5 -> k100, m30-d0.5 -> m30, r0.5 -> r0.5; several radii need an explicit suffix."""
    try:
        return scale_of(neighbourhood)
    except (ConfigError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}; set column_suffix") from None


def load_subsets_config(path: str | Path) -> SubsetsConfig:
    """Read, validate and cross-check a subsets YAML (a bare name means the built-in one)."""
    path = Path(path)
    if not path.suffix and not path.exists():   # a dataset's name, never a way out of the folder
        check_name(str(path), "subsets config")
        path = BUILTIN_SUBSETS / f"{path}.yaml"
    input_file(path, cloud=False)   # before open(): a named pipe would wait for a writer forever
    return subsets_config_from_dict(read_yaml(path, "subsets config"), str(path))


def subsets_config_from_dict(document: Any, where: str = "subsets config") -> SubsetsConfig:
    validate_against(load_schema("subsets"), document, where)
    doc = dict(document)
    neighbourhood = doc.get("neighbourhood", CHAPTER4_NEIGHBOURHOOD)
    config = SubsetsConfig(
        dataset=doc["dataset"],
        description=doc.get("description", ""),
        neighbourhood=neighbourhood,
        column_suffix=doc.get("column_suffix") or column_suffix_of(neighbourhood, where),
        features=tuple(doc.get("features") or CHAPTER4_FEATURES),
        label=doc.get("label", "class"),
        ignore_class=doc.get("ignore_class", -1),
        groups={**DEFAULT_GROUPS, **{k: tuple(v) for k, v in (doc.get("groups") or {}).items()}},
        scorers={m: dict(s or {}) for m, s in (doc.get("scorers") or {m: {} for m in DEFAULT_SCORERS}).items()},
        selection={m: dict(s) for m, s in (doc.get("selection") or {}).items()},
        subsets={k: tuple(v) for k, v in doc["subsets"].items()},
        thesis=dict(doc.get("thesis") or {}),
        source=where,
    )
    _cross_check(config, where)
    return config


def _cross_check(config: SubsetsConfig, where: str) -> None:
    from pcss.selection.scorers import check_settings
    from pcss.selection.subsets import parse_term

    for method, settings in config.scorers.items():
        check_settings(method, settings, f"{where}: scorers")
    for method in config.selection:
        if method not in config.scorers:
            raise ConfigError(f"{where}: selection/{method} but {method!r} is not among the scorers "
                              f"{sorted(config.scorers)}")
    clash = sorted(set(config.groups) & (set(config.features) | {GEOMETRIC} | set(config.scorers)))
    if clash:
        raise ConfigError(f"{where}: group name(s) {clash} clash with a feature, scorer or 'geometric'")
    for name, terms in config.subsets.items():
        for i, term in enumerate(terms):
            parse_term(config, term, f"{where}: subsets/{name}/{i}")
    for method, note in config.thesis.items():
        named = set(note.get("includes", [])) | set(note.get("excludes", []))
        unknown = sorted(named - set(config.features))
        if unknown:
            raise ConfigError(f"{where}: thesis/{method} names unknown feature(s) {unknown}")


def scorer_settings(config: SubsetsConfig, overrides: Mapping[str, Mapping[str, Any]] | None = None
                    ) -> dict[str, dict[str, Any]]:
    """Per-scorer settings from the config with `overrides` (e.g. jobs from the CLI) on top."""
    overrides = overrides or {}
    return {m: {**config.scorers.get(m, {}), **(overrides.get(m) or {})} for m in config.scorers}
