# Helpers of the ranking stage (workflow/rules/ranking.smk): the run's ranking plans and the
# input and param functions of its jobs. Kept apart from the stage's jobs, as the linter asks.
from pcss.selection.stage import SUBSET_KEEP, ranking_plans, subset_of

# dataset -> pcss.selection.stage.RankingPlan (every default filled in; checked at start-up)
RANKING_PLANS = ranking_plans(config, "the workflow config")
RANKING_THREADS = (config.get("ranking") or {}).get("threads", 4)
# A wildcard constraint that matches nothing (a run without a ranking section).
RANKING_DATASETS = "|".join(RANKING_PLANS) or "(?!x)x"


def ranking_dir(name):
    return RANKING.format(dataset=name, nbhd=RANKING_PLANS[name].neighbourhood)


def scorer_settings(name):
    """Scorer -> settings in the config's scorer order, each scorer's settings sorted by name
    (their order means nothing, so rewriting the file in another order reruns no scoring)."""
    return {m: dict(sorted((s or {}).items())) for m, s in RANKING_PLANS[name].subsets.scorers.items()}


def split_feature_data(name, split, nbhd):
    """A split's feature manifest, tile folder and folders of feature tables (so the job's
    input size, which sizes its memory and run time, counts the data it reads)."""
    tiles_dir = checkpoints.convert.get(dataset=name, split=split).output[0]
    return [FEATURE_MANIFEST.format(dataset=name, split=split, nbhd=nbhd), tiles_dir,
            *feature_parts(name, split, nbhd)]


def rank_inputs(wildcards):
    plan = RANKING_PLANS[wildcards.dataset]
    return {
        "manifests": [FEATURE_MANIFEST.format(dataset=wildcards.dataset, split=s, nbhd=wildcards.nbhd)
                      for s in plan.score_on],
        "data": [p for s in plan.score_on for p in split_feature_data(wildcards.dataset, s, wildcards.nbhd)],
    }


def subset_columns(wildcards):
    """The subset's resolved columns, read from subsets.json once the checkpoint has written it
    (a function of the wildcards only: Snakemake's params trigger ignores params derived from
    the input)."""
    plan = RANKING_PLANS[wildcards.dataset]
    chosen = checkpoints.select_features.get(dataset=wildcards.dataset, nbhd=plan.neighbourhood)
    return subset_of(chosen.output.subsets, wildcards.subset).as_dict()


def subset_inputs(wildcards):
    plan = RANKING_PLANS[wildcards.dataset]
    chosen = checkpoints.select_features.get(dataset=wildcards.dataset, nbhd=plan.neighbourhood)
    return {
        "subsets": ancient(chosen.output.subsets),
        "features": FEATURE_MANIFEST.format(dataset=wildcards.dataset, split=wildcards.split,
                                            nbhd=plan.neighbourhood),
    }
