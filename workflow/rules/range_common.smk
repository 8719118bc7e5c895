# Helpers of the Chapter 3 stage (workflow/rules/range.smk): the run's one plan and the input
# functions of its jobs. Kept apart from the stage's jobs, as the linter asks.
import re

from pcss.range.plan import RangePlan


# The one plan of the stage, built once here (the schema was checked by validate_config).
RANGE = RangePlan(config, "the workflow config", check_builds=CHECK_BUILDS)
RANGE_NONE = "(?!x)x"   # a wildcard constraint nothing matches (no experiment in the config)
RANGE_DATASET = "|".join(map(re.escape, RANGE.experiments)) or RANGE_NONE
RANGE_NETWORK = "|".join(map(re.escape, getattr(RANGE, "networks", {}))) or RANGE_NONE
RANGE_SETTING = "w[0-9]+-m[0-9]+-[a-z_-]+"
RANGE_THREADS = RANGE.section.get("threads", 1)


def range_images(dataset, split, setting):
    """The manifest of one split's range images at a setting's width and segment size."""
    exp, s = RANGE.experiments[dataset], RANGE.setting(dataset, setting)
    return RANGE_IMAGES.format(dataset=dataset, split=split, nbhd=exp.spec(s.segment),
                               projection=exp.projection(s.width))


def range_train_inputs(wildcards):
    exp = RANGE.experiments[wildcards.dataset]
    inputs = {"train": [range_images(exp.dataset, t, wildcards.setting) for t in exp.train]}
    if exp.val:
        inputs["val"] = range_images(exp.dataset, exp.val, wildcards.setting)
    return inputs


def range_report_inputs(wildcards):
    """Every metrics document and training history of one dataset, and its figure frames."""
    exp = RANGE.experiments[wildcards.dataset]
    cells = [(s.name, n) for s in exp.settings for n in exp.networks]
    return {
        "metrics": [RANGE_METRICS.format(dataset=exp.dataset, split=exp.test, setting=s, network=n)
                    for s, n in cells],
        "histories": [f"{RANGE_MODEL.format(dataset=exp.dataset, setting=s, network=n)}.history.json"
                      for s, n in cells],
        "frames": [RANGE_FIGURE_FRAMES.format(dataset=exp.dataset, split=exp.test, setting=exp.default.name,
                                              network=n) for n in exp.networks],
    }
