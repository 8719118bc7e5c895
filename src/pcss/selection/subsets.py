"""The subset grammar: named feature subsets (T1..T10, S1..S5, P1..P10) resolved to columns.

A subset is a list of terms (config/subsets/<dataset>.yaml), e.g. ``T8: [xyz, rgb, ig]``:

``xyz``, ``rgb``, ...  a group of cloud-tile columns (config ``groups``);
``geometric``          every scored feature (the config's ``features``);
``ig``, ``chi2``, ...  the features that scorer selected (config ``selection``);
``ig:4``               that scorer's 4 best, whatever the selection says;
``planarity``          one feature by its bare name.

Resolving needs the rankings, so it happens after scoring: cloud columns keep the order the
terms give them, feature columns follow the config's feature order (so the same feature set
always gives the same column order, whichever scorer chose it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping

from pcss.errors import ConfigError
from pcss.selection.config import GEOMETRIC, SubsetsConfig, scorer_settings
from pcss.selection.data import FeatureInput, Scores
from pcss.selection.scorers import SCORERS, score
from pcss.selection.select import Selection, select

_TOP_N = re.compile(r"^([a-z0-9_]+):(\d+)$")


@dataclass(frozen=True)
class Term:
    kind: str      # group | geometric | selected | top | feature
    value: str     # group name, scorer or feature name
    count: int | None = None


@dataclass(frozen=True)
class ResolvedSubset:
    name: str
    terms: tuple[str, ...]
    cloud_columns: tuple[str, ...]
    feature_columns: tuple[str, ...]

    @property
    def columns(self) -> tuple[str, ...]:
        return self.cloud_columns + self.feature_columns

    def as_dict(self) -> dict[str, Any]:
        return {"terms": list(self.terms), "columns": list(self.columns),
                "cloud_columns": list(self.cloud_columns), "feature_columns": list(self.feature_columns)}


def parse_term(config: SubsetsConfig, term: str, where: str) -> Term:
    """Classify one subset term; ConfigError naming `where` if it means nothing."""
    top = _TOP_N.match(term)
    if top and top.group(1) in SCORERS:
        if top.group(1) not in config.scorers:
            raise ConfigError(f"{where}: {term!r} uses scorer {top.group(1)!r}, which the config does not run")
        return Term("top", top.group(1), int(top.group(2)))
    if term in config.groups:
        return Term("group", term)
    if term == GEOMETRIC:
        return Term("geometric", term)
    if term in config.scorers:
        if term not in config.selection:
            raise ConfigError(f"{where}: {term!r} needs selection/{term} in the config")
        return Term("selected", term)
    if term in config.features:
        return Term("feature", term)
    raise ConfigError(f"{where}: unknown subset term {term!r}; use a group {sorted(config.groups)}, "
                      f"{GEOMETRIC!r}, a scorer {sorted(config.scorers)} (or scorer:N), "
                      f"or a feature {list(config.features)}")


def rank(config: SubsetsConfig, features: FeatureInput, classes: Any, *,
         overrides: Mapping[str, Mapping[str, Any]] | None = None, source: Any = None) -> dict[str, Scores]:
    """Score the config's feature columns with every configured scorer."""
    return score(features, classes, config.methods, scorer_settings(config, overrides),
                 columns=config.feature_columns, ignore_class=config.ignore_class, source=source)


def select_features(config: SubsetsConfig, rankings: Mapping[str, Scores | Mapping[str, float]]
                    ) -> dict[str, Selection]:
    """Apply the config's selection of each scorer to its ranking."""
    out = {}
    for method, settings in config.selection.items():
        if method not in rankings:
            raise ConfigError(f"{config.source}: selection/{method} but no {method} ranking was given")
        out[method] = select(rankings[method], method=method, **settings)
    return out


def _top(rankings: Mapping[str, Scores | Mapping[str, float]], method: str, n: int, where: str) -> list[str]:
    if method not in rankings:
        raise ConfigError(f"{where}: no {method} ranking to take the top {n} from")
    return list(select(rankings[method], "top_k", k=n, method=method).selected)


def _term_columns(config: SubsetsConfig, term: Term, selections: Mapping[str, Selection],
                  rankings: Mapping[str, Any], where: str) -> tuple[list[str], list[str]]:
    """(cloud columns, feature columns) of one term."""
    if term.kind == "group":
        return list(config.groups[term.value]), []
    if term.kind == "geometric":
        return [], list(config.feature_columns)
    if term.kind == "feature":
        return [], [config.column_of(term.value)]
    if term.kind == "top":
        return [], _top(rankings, term.value, term.count, where)
    if term.value not in selections:
        raise ConfigError(f"{where}: no selection for {term.value!r} was made")
    return [], list(selections[term.value].selected)


def _ordered(config: SubsetsConfig, chosen: list[str]) -> tuple[str, ...]:
    known = [c for c in config.feature_columns if c in chosen]
    return tuple(known + [c for c in dict.fromkeys(chosen) if c not in known])


def resolve_subset(config: SubsetsConfig, name: str, selections: Mapping[str, Selection],
                   rankings: Mapping[str, Any] | None = None) -> ResolvedSubset:
    if name not in config.subsets:
        raise ConfigError(f"{config.source}: no subset {name!r}; defined: {list(config.subsets)}")
    cloud: list[str] = []
    feats: list[str] = []
    for i, text in enumerate(config.subsets[name]):
        where = f"{config.source}: subsets/{name}/{i}"
        c, f = _term_columns(config, parse_term(config, text, where), selections, rankings or {}, where)
        cloud += c
        feats += f
    return ResolvedSubset(name, config.subsets[name], tuple(dict.fromkeys(cloud)), _ordered(config, feats))


def resolve_subsets(config: SubsetsConfig, selections: Mapping[str, Selection],
                    rankings: Mapping[str, Any] | None = None) -> dict[str, ResolvedSubset]:
    """Every subset of the config, in config order."""
    return {name: resolve_subset(config, name, selections, rankings) for name in config.subsets}


def thesis_differences(config: SubsetsConfig, selections: Mapping[str, Selection]) -> list[str]:
    """Where a selection contradicts what the thesis says it selected (config ``thesis``)."""
    bare = {config.column_of(f): f for f in config.features}
    notes = []
    for method, note in config.thesis.items():
        if method not in selections:
            continue
        chosen = {bare.get(c, c) for c in selections[method].selected}
        if "count" in note and note["count"] != len(chosen):
            notes.append(f"{method}: {len(chosen)} selected, the thesis selected {note['count']}")
        for f in sorted(set(note.get("includes", [])) - chosen):
            notes.append(f"{method}: {f} not selected, the thesis selected it")
        for f in sorted(set(note.get("excludes", [])) & chosen):
            notes.append(f"{method}: {f} selected, the thesis did not select it")
        other = note.get("same_as")
        if other in selections and set(selections[other].selected) != set(selections[method].selected):
            notes.append(f"{method}: selection differs from {other}'s, the thesis's were the same")
    return notes
