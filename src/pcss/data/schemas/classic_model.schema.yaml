$schema: "https://json-schema.org/draft/2020-12/schema"
title: header.json of a pcss classic model file (.pcssmodel, format 2)
description: >
  What pcss.classic.model_io.save_model writes beside the pipeline. A header is input (a file can
  be edited or crafted): load_model checks the format and its version first, then this schema,
  then what a schema cannot say (each neighbourhood reads and is bounded, the features are the
  registry's, their columns at the neighbourhoods give every feature column, one LAS code per
  class). The metadata is free (the writer's record:
  the workflow's training statistics, timings, parameters...), except for the keys pcss predict
  reads from it: ground (the ground filter's settings), las_codes and normalisation.
type: object
additionalProperties: false
required: [format, format_version, feature_columns, class_names, neighbourhoods, features]
properties:
  format: {const: pcss-classic-model}
  format_version: {type: integer, minimum: 2}
  pcss_version: {$ref: "#/$defs/version"}
  sklearn_version: {$ref: "#/$defs/version"}
  numpy_version: {$ref: "#/$defs/version"}
  pickle_protocol: {type: integer, minimum: 2, maximum: 5}
  feature_columns: {$ref: "#/$defs/names", minItems: 1}
  class_names: {$ref: "#/$defs/names", minItems: 1}
  neighbourhoods:
    description: The neighbourhood specs the feature columns are computed at (none for point features only).
    type: array
    items: {type: string, maxLength: 200}
    maxItems: 16
  features: {$ref: "#/$defs/names"}
  metadata:
    type: [object, "null"]
    properties:
      ground:
        description: pcss.features.ground.GroundSettings (metres; slope dz/dx).
        type: object
        additionalProperties: false
        properties:
          cell: {type: number, minimum: 0.01, maximum: 100}
          max_window: {type: number, exclusiveMinimum: 0, maximum: 1000}
          slope: {type: number, exclusiveMinimum: 0, maximum: 100}
          dh0: {type: number, exclusiveMinimum: 0, maximum: 1000}
          dh_max: {type: number, exclusiveMinimum: 0, maximum: 1000}
      las_codes:
        description: The LAS classification code of each class (null where the model has none).
        type: [array, "null"]
        items: {type: integer, minimum: 0, maximum: 255}
        maxItems: 1024
      normalisation:
        type: [object, "null"]
        properties:
          mode: {enum: [train, per_cloud_zscore, per_cloud_minmax]}
          train_stats:
            description: >
              pcss.classic.normalise.CloudStats.as_dict of the training cloud: per feature column
              its count, mean, std, min and max (null where undefined: a column of no value).
            type: [object, "null"]
            maxProperties: 4096
            additionalProperties:
              type: object
              additionalProperties: false
              required: [count, mean, std, min, max]
              properties:
                count: {type: integer, minimum: 0}
                mean: {type: [number, "null"]}
                std: {type: [number, "null"], minimum: 0}
                min: {type: [number, "null"]}
                max: {type: [number, "null"]}
$defs:
  version: {type: [string, "null"], maxLength: 200}
  names:
    description: Each name once (a column or class given twice is ambiguous).
    type: array
    items: {type: string, minLength: 1, maxLength: 200}
    maxItems: 4096
    uniqueItems: true
