# pcss: the thesis experiments as one workflow. Thin on purpose: config, validation, includes, targets.
from pcss.config import validate_config

configfile: "config/config.yaml"


config = validate_config(config, "the workflow config")


include: "workflow/rules/common.smk"
include: "workflow/rules/datasets.smk"


rule all:
    default_target: True
    input:
        "results/summary/points_per_class.csv",
        "results/summary/points_per_class.md",
