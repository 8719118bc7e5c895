# pcss: the thesis experiments as one workflow. Thin on purpose: config, validation, includes, targets.
import os

from pcss.config import validate_config

# The embedded demo unless a config is given (--configfile config/thesis.yaml replaces it whole,
# rather than being merged into the demo's dataset list).
if not config:

    configfile: os.path.join(workflow.basedir, "config", "config.yaml")


config = validate_config(config, "the workflow config")


# Set by validate_config from datasets_root unless the environment has it; passed to cluster jobs.
envvars:
    "PCSS_DATASETS_ROOT",


include: "workflow/rules/common.smk"
include: "workflow/rules/resources.smk"
include: "workflow/rules/datasets.smk"
include: "workflow/rules/download.smk"
include: "workflow/rules/features.smk"
include: "workflow/rules/ml.smk"
include: "workflow/rules/ranking.smk"


# Each rule file adds its stage's outputs for this config to DEFAULT_TARGETS.
rule all:
    default_target: True
    input:
        DEFAULT_TARGETS,
