$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss run config, ranking section (thesis Chapter 4, first half)
description: >
  Which datasets of the run get their features ranked (IG, Chi², ReliefF, RF importance),
  selected and turned into input subsets, and from which feature tables. Validated by
  pcss.workflow.validate_config; cross-checked against the rest of the run config (datasets,
  splits, features:) by pcss.selection.stage.ranking_plans. Unknown keys are errors.
  Outputs: results/ranking/<dataset>/<nbhd>/{scores,scoring,selection,subsets}.json and
  figures/<dataset>_<method>.png; results/subsets/<dataset>/<split>/<subset>/<tile>.parquet
  with a manifest.json per subset and split.
type: object
additionalProperties: false
properties:
  threads:
    description: Threads of a scoring job (ReliefF's kd-tree queries, the random forest).
    type: integer
    minimum: 1
    default: 4
  datasets:
    description: Dataset of the run -> how it is ranked (an empty object takes every default).
    type: object
    default: {}
    propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
    additionalProperties:
      type: [object, "null"]
      additionalProperties: false
      properties:
        subsets:
          description: >
            The subsets config: a built-in name (pcss/data/subsets/, without .yaml) or a path to a YAML
            file (relative paths from the working directory). Default: the dataset's name.
          type: string
          minLength: 1
        neighbourhood:
          description: >
            The feature tables to score (a spec among features/<dataset>). Default, and the only
            value allowed: the subsets config's neighbourhood, whose column names it scores.
          type: string
          pattern: "^(r[0-9.]+(-[0-9.]+)*|[km][0-9]+-d[0-9.]+)$"
        score_on:
          description: Splits whose core points are scored (the training data). Default [train].
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: string, minLength: 1}
        materialise:
          description: Splits whose subset tables are written (default every split of the run).
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: string, minLength: 1}
        max_points:
          description: >
            Score a seeded uniform sample of this many core points instead of all of them (null:
            all). Bounds the scoring job's memory on the full datasets.
          type: [integer, "null"]
          minimum: 2
        seed:
          description: Seed of that sample (default the run's seed). Scorer seeds are in the subsets config.
          type: [integer, "null"]
          minimum: 0
        fill_undefined:
          description: >
            Value written into subset tables where a feature is undefined (too few neighbours,
            buffer rows); null keeps NaN for the network job to handle.
          type: [number, "null"]
