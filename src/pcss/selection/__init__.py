"""Feature ranking and subsets (thesis Chapter 4, first half).

Scorers, each ``f(features, classes, *, columns=None, ignore_class=None, ...) -> Scores``:
``info_gain`` (eq. 4.1), ``chi_squared`` (eq. 4.2), ``relieff`` (eq. 4.3), ``rf_importance``
(Chapter 2's random-forest importance); ``score`` runs several by name (``SCORERS``).
``select`` keeps features by threshold, top k or largest gap. The subset grammar
(``load_subsets_config``, ``resolve_subsets``) turns config/subsets/<dataset>.yaml into column
lists, and ``materialise_subset`` writes a subset's per-point input table.
"""

from pcss.selection.chi2 import chi2_of_table, chi_squared
from pcss.selection.config import (CHAPTER4_FEATURES, CHAPTER4_NEIGHBOURHOOD, SubsetsConfig,
                                   load_subsets_config, subsets_config_from_dict)
from pcss.selection.data import Prepared, Scores, prepare
from pcss.selection.discretise import discretise, mdl_codes
from pcss.selection.files import (materialise_subset, read_scores_json, read_scoring_inputs,
                                  subset_table, write_scores_json, write_subsets_json)
from pcss.selection.forest import rf_importance
from pcss.selection.info_gain import info_gain, information_gain_of_table
from pcss.selection.relieff import relieff
from pcss.selection.scorers import SCORERS, score
from pcss.selection.select import Selection, select
from pcss.selection.subsets import (ResolvedSubset, rank, resolve_subset, resolve_subsets,
                                    select_features, thesis_differences)

__all__ = [
    "CHAPTER4_FEATURES", "CHAPTER4_NEIGHBOURHOOD", "SCORERS", "Prepared", "ResolvedSubset", "Scores",
    "Selection", "SubsetsConfig", "chi2_of_table", "chi_squared", "discretise", "info_gain",
    "information_gain_of_table", "load_subsets_config", "materialise_subset", "mdl_codes", "prepare",
    "rank", "read_scores_json", "read_scoring_inputs", "relieff", "resolve_subset", "resolve_subsets",
    "rf_importance", "score", "select", "select_features", "subset_table", "subsets_config_from_dict",
    "thesis_differences", "write_scores_json", "write_subsets_json",
]
