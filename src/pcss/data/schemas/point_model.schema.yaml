$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss point network sidecar (RandLA-Net, "kind" "point network")
description: >
  The keys pcss.points.jobs.train_randlanet writes beside every torch model's
  (torch_model.schema.yaml, merged by pcss.train.sidecars.sidecar_schema). The bounds keep what
  loading and the test pass allocate sane: points per sample, neighbours, layers and widths,
  patches per network call, the grid cell and the voting threshold (the pass runs until every
  point's possibility passes it: each patch adds at most 1). pcss.points.jobs.check_point_sidecar
  checks what must agree (in_channels = 3 + the columns, n_classes = the class names, one
  sampling ratio per layer, a patch big enough for its last layer's k, the neighbourhood, one
  label id per class of an imported model).
required: [subset, subset_label, columns, neighbourhood, sampling, feature_scaling, offset]
allOf:
  - if: {not: {required: [imported]}}
    then: {required: [class_weights, train_points, train_points_subsampled]}
properties:
  kind: {const: point network}
  imported:
    description: >
      A network pcss did not train: `pcss import-model open3d-ml` wrote it from an Open3D-ML
      checkpoint and config (pcss.points.open3d_ml). What its class indices mean in the source
      dataset (label_ids: the dataset's label of each class index; the ignored labels, which
      the network never predicts), the frame and inputs its dataset class fed (also in offset,
      sampling, columns and feature_scaling, which prediction reads), and where it came from.
    type: object
    additionalProperties: false
    required: [source, config, dataset_class, checkpoint, checkpoint_sha256, label_ids, ignored_labels, frame,
               inputs]
    properties:
      source: {const: Open3D-ML}
      version: {type: [string, "null"], maxLength: 200}
      config: {$ref: "#/$defs/text"}
      config_sha256: {$ref: "#/$defs/sha256"}
      dataset_class: {$ref: "#/$defs/name"}
      checkpoint: {$ref: "#/$defs/text"}
      checkpoint_sha256: {$ref: "#/$defs/sha256"}
      epoch: {type: [integer, "null"], minimum: 0}
      label_ids: {$ref: "#/$defs/counts"}
      ignored_labels:
        type: array
        maxItems: 1024
        items:
          type: object
          additionalProperties: false
          required: [id, name]
          properties:
            id: {type: integer}
            name: {type: [string, "null"], maxLength: 200}
      frame: {$ref: "#/$defs/text"}
      inputs: {$ref: "#/$defs/text"}
      training_augment:
        description: The config's augmentations Open3D-ML applies in training only (not at test).
        type: array
        items: {$ref: "#/$defs/name"}
        maxItems: 64
      notes: {type: array, items: {$ref: "#/$defs/text"}, maxItems: 64}
  architecture:
    description: pcss.points.randlanet.RandLANet's arguments (network_options of the points config).
    type: object
    additionalProperties: false
    required: [network, in_channels, n_classes, dims]
    properties:
      network: {const: randlanet}
      in_channels: {type: integer, minimum: 3, maximum: 1027}
      n_classes: {type: integer, minimum: 1, maximum: 1024}
      dims:
        type: array
        items: {type: integer, minimum: 2, maximum: 2048, multipleOf: 2}
        minItems: 1
        maxItems: 8
      feature_dim: {type: integer, minimum: 1, maximum: 1024}
      dropout: {type: number, minimum: 0, exclusiveMaximum: 1}
      bn_momentum: {type: number, exclusiveMinimum: 0, maximum: 1}
  subset: {$ref: "#/$defs/text"}
  subset_label: {$ref: "#/$defs/text"}
  columns:
    description: The feature columns fed after x, y, z, in order.
    type: array
    items: {$ref: "#/$defs/name"}
    uniqueItems: true
    maxItems: 1024
  neighbourhood:
    description: The neighbourhood the geometric feature columns were computed at (null for none).
    type: [string, "null"]
    maxLength: 200
  sampling:
    description: pcss.points.data.SamplingConfig.to_dict (recenter, normalize, inference_batch may be absent).
    type: object
    additionalProperties: false
    required: [num_points, k, ratios, grid, noise, threshold, smoothing]
    properties:
      num_points: {type: integer, minimum: 1, maximum: 1048576}
      k: {type: integer, minimum: 1, maximum: 128}
      ratios:
        type: array
        items: {type: integer, minimum: 1, maximum: 64}
        minItems: 1
        maxItems: 8
      grid: {type: number, minimum: 0.001, maximum: 10}
      noise: {type: [number, "null"], minimum: 0, maximum: 10}
      # At least 0.001 (the points config's bound too, points.schema.yaml): every possibility
      # starts below 0.001 (pcss.points.sampling), so the pass then ends only when every point
      # was in a patch; at 1e-300 it ends before the first patch, with no point predicted.
      threshold: {type: number, minimum: 0.001, maximum: 10}
      smoothing: {type: number, minimum: 0, exclusiveMaximum: 1}
      recenter:
        type: array
        items: {enum: [0, 1, 2]}
        uniqueItems: true
      normalize: {enum: [linear, none]}
      inference_batch: {type: integer, minimum: 1, maximum: 256}
  feature_scaling:
    description: pcss.points.data.FeatureScaling.to_dict (one mean and one deviation per column).
    type: object
    additionalProperties: false
    required: [columns, mean, std]
    properties:
      columns: {type: array, items: {$ref: "#/$defs/name"}, maxItems: 1024}
      mean: {$ref: "#/$defs/numbers"}
      std: {type: array, items: {type: number, exclusiveMinimum: 0}, maxItems: 1024}
  offset:
    description: The training tiles' offset (metres), the model's frame.
    type: array
    items: {type: number, minimum: -1.0e+9, maximum: 1.0e+9}
    minItems: 3
    maxItems: 3
  class_weights:
    type: object
    additionalProperties: false
    required: [formula, eps, weights, point_counts]
    properties:
      formula: {enum: [median_frequency, inverse_frequency, inverse_log, none]}
      eps: {type: number, exclusiveMinimum: 0}
      weights: {$ref: "#/$defs/numbers"}
      point_counts: {$ref: "#/$defs/counts"}
  train_points: {$ref: "#/$defs/count"}
  train_points_subsampled: {$ref: "#/$defs/count"}
$defs:
  sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
