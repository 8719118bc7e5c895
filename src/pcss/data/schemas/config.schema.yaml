$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss workflow configuration
description: >
  Validated at start-up (Snakefile). Unknown keys are errors, so a typo stops the run with the
  key's name instead of failing deep inside a job.
type: object
additionalProperties: false
required: [datasets]
properties:
  seed:
    description: Seed of every random choice (synthetic scenes, samples, model initialisation).
    type: integer
    minimum: 0
    default: 42
  datasets_root:
    description: >
      Folder holding the thesis datasets' raw files (<root>/<name>/raw); exported as
      PCSS_DATASETS_ROOT for the dataset entries unless that variable is already set.
    type: string
    default: resources/datasets
  mirror:
    description: >
      Base URL of a copy of the datasets' archives, laid out as <mirror>/<dataset>/<archive
      name> (the names in the dataset entries' source/archives). When set, every archive is
      fetched from it, also those of datasets that need registration or have no known address:
      a mirror is where a group keeps the copies it has the right to. Unset: each archive's own
      url, and a stop with instructions where there is none.
    type: string
    pattern: "^(https?|ftp)://\\S+$"
  download:
    description: How archives are fetched (pcss.datasets.download.fetch).
    type: object
    additionalProperties: false
    default: {}
    properties:
      attempts:
        description: Tries per archive before giving up (transient errors only; a 404 fails at once).
        type: integer
        minimum: 1
        default: 5
      backoff_s:
        description: Wait before the second try; doubled before each later one.
        type: number
        minimum: 0
        default: 2
      timeout_s:
        description: Seconds without data after which a connection counts as dropped (then resumed).
        type: number
        exclusiveMinimum: 0
        default: 60
  extraction:
    description: >
      Limits on what one archive may expand to (pcss.datasets.extract.extract), so that a
      damaged or malicious archive cannot fill the disk; past them nothing is extracted. Unset
      keys keep the library's defaults (pcss.datasets.extract.MAX_BYTES, MAX_RATIO).
    type: object
    additionalProperties: false
    properties:
      max_bytes:
        description: Most bytes one archive may extract to (default 200 GiB).
        type: integer
        minimum: 1
      max_ratio:
        description: >
          Most times its own size one archive may extract to (default 100); not applied below
          64 MiB of output.
        type: number
        minimum: 1
  dataset_dirs:
    description: >
      Folders of your own dataset entries (one <name>.yaml per dataset, schema
      pcss/data/schemas/dataset.schema.yaml), searched in order before the built-in entries
      (pcss/data/datasets/): an entry here with a built-in name replaces the built-in one.
      Relative paths are relative to the working directory.
    type: array
    items: {type: string}
    default: []
  chunk_points:
    description: Points read per chunk when converting (bounds memory for huge files).
    type: integer
    minimum: 1000
    default: 1000000
  feature_job_points:
    description: >
      Tiles are grouped into feature jobs of at least this many points (core and buffer), in tile
      order; a tile that large is a job of its own (pcss.io.tiles.tile_parts). A job's start-up
      costs about 1.5 s, more than a tile of 50,000 points takes; 1 gives one job per tile.
    type: integer
    minimum: 1
    default: 500000
  synthetic:
    description: >
      Parameters of the synthetic demo scenes; keys are the fields of
      pcss.datasets.synthetic.AlsConfig / MlsConfig / FramesConfig (checked against them).
    type: object
    default: {}
    additionalProperties: false
    properties:
      als: {type: object}
      mls: {type: object}
      frames: {type: object}
  features:
    description: >
      Neighbourhood specs whose feature tables the run computes, per dataset of the run:
      r0.5-1-1.5-2-3 (spheres, all radii from one search), k100-d0.5 (k nearest within d),
      m30-d0.5 (at least m neighbours, grown from d). The spec is part of the output path.
    type: object
    default: {}
    additionalProperties:
      type: array
      minItems: 1
      items:
        type: string
        pattern: "^(r[0-9.]+(-[0-9.]+)*|[km][0-9]+-d[0-9.]+)$"
  feature_names:
    description: Features to compute (pcss.features.registry names); null for every geometric feature.
    type: [array, "null"]
    items: {type: string}
    default: null
  threads:
    description: Threads per job of each stage.
    type: object
    default: {}
    additionalProperties: false
    properties:
      features: {type: integer, minimum: 1, default: 2}
      train: {type: integer, minimum: 1, default: 2}
  classic:
    description: Chapter 2 experiment grid (classifiers × supports × datasets); schema pcss/data/schemas/classic.schema.yaml.
    type: object
  ranking:
    description: Chapter 4 feature ranking, selection and subsets; schema pcss/data/schemas/ranking.schema.yaml.
    type: object
  range:
    description: Chapter 3 range-image networks (width, segment size, bands); schema pcss/data/schemas/range.schema.yaml.
    type: object
  points:
    description: Chapter 4 point networks (RandLA-Net per feature subset); schema pcss/data/schemas/points.schema.yaml.
    type: object
  datasets:
    description: Datasets this run uses, by registry name, with per-run options.
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        splits:
          description: Splits to convert (default every split of the registry entry).
          type: array
          items: {type: string}
          minItems: 1
        class_map:
          description: Which of the dataset's class maps makes the `class` column (default its default_class_map).
          type: string
