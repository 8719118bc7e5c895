"""Feature ranking and subsets (thesis Chapter 4, first half).

Scorers, each ``f(features, classes, *, columns=None, ignore_class=None, ...) -> Scores``:
``info_gain`` (eq. 4.1), ``chi_squared`` (eq. 4.2), ``relieff`` (eq. 4.3), ``rf_importance``
(Chapter 2's random-forest importance); ``score`` runs several by name (``SCORERS``).
``select`` keeps features by threshold, top k or largest gap. The subset grammar
(``load_subsets_config``, ``resolve_subsets``) turns config/subsets/<dataset>.yaml into column
lists, and ``materialise_subset`` writes a subset's per-point input table.
"""

from pcss.lazy import lazy_names

# Each name imported from its module on first use: a subset job needs neither the scorers nor scipy.
_HOMES = {
    "CHAPTER4_FEATURES": "config", "CHAPTER4_NEIGHBOURHOOD": "config", "Prepared": "data",
    "ResolvedSubset": "subsets", "SCORERS": "scorers", "Scores": "data", "Selection": "select",
    "SubsetsConfig": "config", "chi2_of_table": "chi2", "chi_squared": "chi2",
    "discretise": "discretise", "info_gain": "info_gain", "information_gain_of_table": "info_gain",
    "load_subsets_config": "config", "materialise_subset": "files", "mdl_codes": "discretise",
    "prepare": "data", "rank": "subsets", "read_scores_json": "files",
    "read_scoring_inputs": "files", "relieff": "relieff", "resolve_subset": "subsets",
    "resolve_subsets": "subsets", "rf_importance": "forest", "score": "scorers", "select": "select",
    "select_features": "subsets", "subset_table": "files", "subsets_config_from_dict": "config",
    "thesis_differences": "subsets", "write_scores_json": "files", "write_subsets_json": "files",
}
__getattr__, __dir__ = lazy_names(__name__, globals(), _HOMES)

__all__ = [
    "CHAPTER4_FEATURES", "CHAPTER4_NEIGHBOURHOOD", "SCORERS", "Prepared", "ResolvedSubset", "Scores",
    "Selection", "SubsetsConfig", "chi2_of_table", "chi_squared", "discretise", "info_gain",
    "information_gain_of_table", "load_subsets_config", "materialise_subset", "mdl_codes", "prepare",
    "rank", "read_scores_json", "read_scoring_inputs", "relieff", "resolve_subset", "resolve_subsets",
    "rf_importance", "score", "select", "select_features", "subset_table", "subsets_config_from_dict",
    "thesis_differences", "write_scores_json", "write_subsets_json",
]
