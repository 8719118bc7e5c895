# pcss: the thesis experiments as one workflow. Thin on purpose: config, validation, includes, targets.
import os

from pcss.workflow import validate_config

# The embedded demo unless a config is given (--configfile config/thesis.yaml replaces it whole,
# rather than being merged into the demo's dataset list).
if not config:

    configfile: os.path.join(workflow.basedir, "config", "config.yaml")


config = validate_config(config, "the workflow config")

# The team's real samples beside the checkout, when they are there (the library itself has no
# default outside the working directory; PCSS_SHARED_DATA set by the caller wins).
_shared = os.path.join(workflow.basedir, "..", "shared", "data")
if os.path.isdir(_shared):
    os.environ.setdefault("PCSS_SHARED_DATA", os.path.abspath(_shared))


# Set by validate_config from datasets_root unless the environment has it; passed to cluster jobs.
envvars:
    "PCSS_DATASETS_ROOT",


include: "workflow/rules/common.smk"
include: "workflow/rules/resources.smk"
include: "workflow/rules/datasets.smk"
include: "workflow/rules/download.smk"
include: "workflow/rules/features.smk"
include: "workflow/rules/classic.smk"
include: "workflow/rules/ranking.smk"


# Each rule file adds its stage's outputs for this config to DEFAULT_TARGETS.
rule all:
    default_target: True
    input:
        DEFAULT_TARGETS,
