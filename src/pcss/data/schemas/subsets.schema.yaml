$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss feature ranking and subsets of one dataset (pcss/data/subsets/<name>.yaml, or your own file)
description: >
  Which features are scored, how (scorer settings), how many are kept per scorer (selection),
  and the named input subsets built from them (thesis section 4.5.1). Loaded and cross-checked
  by pcss.selection.subsets.load_subsets_config; unknown keys are errors.
type: object
additionalProperties: false
required: [dataset, subsets]
$defs:
  name: {type: string, pattern: "^[A-Za-z_][A-Za-z0-9_]*$"}
  columns:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, minLength: 1}
  selection:
    type: object
    additionalProperties: false
    required: [mode]
    properties:
      mode: {enum: [threshold, top_k, largest_gap]}
      k: {type: integer, minimum: 1, description: "top_k: how many to keep"}
      threshold: {type: number, description: "threshold: keep scores above this value"}
      fraction:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        description: "threshold: keep scores above this fraction of the best score"
      min_features: {type: integer, minimum: 1, default: 1, description: "largest_gap: keep at least"}
      max_features: {type: integer, minimum: 1, description: "largest_gap: keep at most"}
  thesis_note:
    type: object
    additionalProperties: false
    description: what the thesis says about this scorer's selection (documentation; reported, not enforced)
    properties:
      count: {type: integer, minimum: 0}
      includes: {type: array, items: {type: string}}
      excludes: {type: array, items: {type: string}}
      same_as: {type: string}
      note: {type: string}
properties:
  dataset: {type: string, minLength: 1, description: "dataset registry name"}
  description: {type: string}
  neighbourhood:
    type: string
    default: k100-d0.5
    description: >
      The feature neighbourhood (pcss.features.neighbourhoods spec string); Chapter 4 is
      k100-d0.5, the 100 nearest points within 0.5 m.
  column_suffix:
    type: string
    description: >
      Suffix of the feature columns, planarity -> planarity_<suffix>; default the
      neighbourhood spec up to "-d" (k100-d0.5 -> k100).
  features:
    description: the scored features (bare names); default the nine of eqs. 4.5-4.13
    $ref: "#/$defs/columns"
  label: {type: string, default: class, description: "class column of the cloud tile"}
  ignore_class:
    type: [integer, "null"]
    default: -1
    description: class id of ignored points (left out of scoring, kept in subset tables)
  groups:
    type: object
    description: >
      Named groups of cloud-tile columns usable as subset terms; merged over the defaults
      xyz: [x, y, z] and rgb: [red, green, blue].
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/columns"}
  scorers:
    type: object
    description: >
      The scorers to run and their settings (keyword arguments of the pcss.selection scorer
      functions, checked against them). Default: ig, chi2 and relieff with their defaults.
    additionalProperties: false
    properties:
      ig: {type: [object, "null"]}
      chi2: {type: [object, "null"]}
      relieff: {type: [object, "null"]}
      rf: {type: [object, "null"]}
  selection:
    type: object
    description: how many features each scorer keeps; a scorer named as a subset term needs one
    additionalProperties: false
    properties:
      ig: {$ref: "#/$defs/selection"}
      chi2: {$ref: "#/$defs/selection"}
      relieff: {$ref: "#/$defs/selection"}
      rf: {$ref: "#/$defs/selection"}
  subsets:
    type: object
    minProperties: 1
    description: >
      name -> list of terms. A term is a group (xyz, rgb, ...), "geometric" (every scored
      feature), a scorer (ig, chi2, relieff, rf: the features it selected), "scorer:N" (its N
      best), or one feature's bare name.
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties:
      type: array
      minItems: 1
      items: {type: string, minLength: 1}
  thesis:
    type: object
    additionalProperties: false
    properties:
      ig: {$ref: "#/$defs/thesis_note"}
      chi2: {$ref: "#/$defs/thesis_note"}
      relieff: {$ref: "#/$defs/thesis_note"}
      rf: {$ref: "#/$defs/thesis_note"}
