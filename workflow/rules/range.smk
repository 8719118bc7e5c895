# Chapter 3: range images, U-Net / SegNet / SegUNet3D, metrics on points, Tables 3.1-3.8 and
# Figures 3.6-3.9.
#
#   a split's tiles + feature tables ──range_images──▶ results/range/images/<dataset>/<split>/<nbhd>/<projection>/
#                                                      (one .npz per frame; manifest.json last)
#   training (+ val) images ──train_range──▶ results/range/models/<dataset>/<setting>/<network>.safetensors
#                                            (+ .json sidecar, .history.json; checkpoints under results/range/checkpoints/)
#   model + test images ──evaluate_range──▶ results/range/metrics/<dataset>/<split>/<setting>/<network>.json
#                                           results/range/frames/<dataset>/<split>/<setting>/<network>.npz (figure frames)
#   metrics + histories + frames ──chapter3_report──▶ results/report/chapter3/<dataset>/
#
# <setting> = w<width>-m<segment>-<bands> (pcss.range.plan). The grid is config `range` (schema
# pcss/data/schemas/range.schema.yaml). A training job's params are its own network's options and
# its setting's, so changing one network reruns only that network's jobs and the report.
include: "range_common.smk"


rule range_images:
    input:
        tiles=lambda w: checkpoints.convert.get(dataset=w.dataset, split=w.split).output[0],
        features=FEATURE_MANIFEST,
    output:
        RANGE_IMAGES,
    wildcard_constraints:
        dataset=RANGE_DATASET,
        projection="h[0-9]+-w[0-9]+-(angles|sensor)",
    priority: RANGE_PRIORITY
    log:
        "logs/range/images/{dataset}/{split}/{nbhd}/{projection}.log",
    threads: RANGE_THREADS
    resources:
        mem_mb=mem_mb_for(2000),
        runtime=runtime_for(30, per_gb=30),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/range_images.py"


rule train_range:
    input:
        unpack(range_train_inputs),
    output:
        model=f"{RANGE_MODEL}.safetensors",
        sidecar=f"{RANGE_MODEL}.json",
        history=f"{RANGE_MODEL}.history.json",
    wildcard_constraints:
        dataset=RANGE_DATASET,
        setting=RANGE_SETTING,
        network=RANGE_NETWORK,
    params:
        settings=lambda w: RANGE.train_params(w.dataset, w.setting, w.network),
        checkpoints=lambda w: checkpoint_folder(RANGE_CHECKPOINTS.format(**w), RANGE.train_params(w.dataset, w.setting, w.network)),
    priority: RANGE_PRIORITY
    log:
        "logs/range/train/{dataset}/{setting}/{network}.log",
    threads: RANGE_THREADS
    resources:
        **gpu_resources(cpus_per_gpu=RANGE_THREADS),
        mem_mb=mem_mb_for(4000),
        runtime=runtime_for(240),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/train_range.py"


rule evaluate_range:
    input:
        model=f"{RANGE_MODEL}.safetensors",
        sidecar=f"{RANGE_MODEL}.json",
        images=lambda w: range_images(w.dataset, w.split, w.setting),
    output:
        metrics=RANGE_METRICS,
        frames=RANGE_FIGURE_FRAMES,
    wildcard_constraints:
        dataset=RANGE_DATASET,
        setting=RANGE_SETTING,
        network=RANGE_NETWORK,
    params:
        settings=lambda w: RANGE.evaluate_params(w.dataset, w.setting, w.network),
    log:
        "logs/range/evaluate/{dataset}/{split}/{setting}/{network}.log",
    threads: RANGE_THREADS
    resources:
        **gpu_resources(cpus_per_gpu=RANGE_THREADS),
        mem_mb=mem_mb_for(4000),
        runtime=runtime_for(60),
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/evaluate_range.py"


rule chapter3_report:
    input:
        unpack(range_report_inputs),
    output:
        report(
            f"{CHAPTER3}/{{dataset}}/index.md",
            caption="../report/chapter3.rst",
            category="Chapter 3",
            labels=lambda w: {"dataset": w.dataset},
        ),
    wildcard_constraints:
        dataset=RANGE_DATASET,
    params:
        layout=lambda w: RANGE.experiments[w.dataset].report,
        default=lambda w: RANGE.experiments[w.dataset].default.name,
    log:
        "logs/range/report/{dataset}.log",
    localrule: True
    conda:
        "../envs/pcss.yaml"
    script:
        "../scripts/report_chapter3.py"


DEFAULT_TARGETS.extend(f"{CHAPTER3}/{d}/index.md" for d, _ in RANGE.report_cells())
