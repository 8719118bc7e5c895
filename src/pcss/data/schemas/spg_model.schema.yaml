$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss Superpoint Graph sidecar ("kind" "superpoint graph")
description: >
  The keys pcss.points.spg_jobs.train_spg writes beside every torch model's
  (torch_model.schema.yaml, merged by pcss.train.sidecars.sidecar_schema). Prediction partitions
  a new cloud with `partition`, links its superpoints by `adjacency`, draws `sampling/points`
  points per superpoint `sampling/test_samples` times: the bounds keep that sane.
  pcss.points.spg_jobs.check_spg_sidecar checks what must agree (in_features = 3 + the columns,
  n_classes = the class names, points and min_points = sampling's, the neighbourhood).
required: [subset, subset_label, columns, neighbourhood, partition, adjacency, sampling, feature_scaling,
           edge_scaling, offset, class_weights, train_points, train_superpoints]
properties:
  kind: {const: superpoint graph}
  architecture:
    description: pcss.points.spg_jobs.build_spg's record.
    type: object
    additionalProperties: false
    required: [network, in_features, n_classes, points, min_points, iterations]
    properties:
      network: {const: spg}
      in_features: {type: integer, minimum: 3, maximum: 1027}
      n_classes: {type: integer, minimum: 1, maximum: 1024}
      points: {type: integer, minimum: 1, maximum: 4096}
      min_points: {type: integer, minimum: 1, maximum: 4096}
      iterations: {type: integer, minimum: 0, maximum: 100}
  subset: {$ref: "#/$defs/text"}
  subset_label: {$ref: "#/$defs/text"}
  columns:
    description: The point channels fed after x, y, z, in order.
    type: array
    items: {$ref: "#/$defs/name"}
    uniqueItems: true
    maxItems: 1024
  neighbourhood:
    description: The neighbourhood the geometric feature columns were computed at (null for none).
    type: [string, "null"]
    maxLength: 200
  partition:
    description: pcss.points.partition.PartitionConfig.to_dict, the training graphs' partition.
    type: object
    additionalProperties: false
    required: [voxel, k_geometric, k_adjacency, verticality_weight, cut_pursuit]
    properties:
      voxel: {type: number, minimum: 0.001, maximum: 10}
      k_geometric: {type: integer, minimum: 1, maximum: 200}
      k_adjacency: {type: integer, minimum: 1, maximum: 100}
      verticality_weight: {type: number, minimum: 0, maximum: 100}
      cut_pursuit:
        type: object
        additionalProperties: false
        required: [reg_strength, flow_steps, kmeans_iterations, kmeans_restarts, max_iterations, tolerance,
                   swap_rounds, settle, seed]
        properties:
          reg_strength: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
          flow_steps: {type: integer, minimum: 1, maximum: 20}
          kmeans_iterations: {type: integer, minimum: 1, maximum: 100}
          kmeans_restarts: {type: integer, minimum: 1, maximum: 100}
          max_iterations: {type: integer, minimum: 1, maximum: 1000}
          tolerance: {type: number, minimum: 0, maximum: 1}
          swap_rounds: {type: integer, minimum: 0, maximum: 100}
          settle: {type: number, minimum: 0, maximum: 1}
          seed: {type: integer, minimum: 0}
          min_piece: {type: integer, minimum: 1, maximum: 1000000000}
  adjacency: {enum: [delaunay, knn]}
  sampling:
    description: pcss.points.spg_samples.SpgSampling.to_dict.
    type: object
    additionalProperties: false
    required: [points, min_points, neighbourhoods, order, max_superpoints, rotate, jitter, jitter_clip,
               test_samples]
    properties:
      points: {type: integer, minimum: 1, maximum: 4096}
      min_points: {type: integer, minimum: 1, maximum: 4096}
      neighbourhoods: {type: integer, minimum: 0, maximum: 1000000}
      order: {type: integer, minimum: 0, maximum: 100}
      max_superpoints: {type: integer, minimum: 0, maximum: 1000000}
      rotate: {type: boolean}
      jitter: {type: number, minimum: 0, maximum: 1}
      jitter_clip: {type: number, minimum: 0, maximum: 1}
      test_samples: {type: integer, minimum: 1, maximum: 100}
  feature_scaling:
    description: pcss.points.data.FeatureScaling.to_dict (one mean and one deviation per column).
    type: object
    additionalProperties: false
    required: [columns, mean, std]
    properties:
      columns: {type: array, items: {$ref: "#/$defs/name"}, maxItems: 1024}
      mean: {$ref: "#/$defs/numbers"}
      std: {type: array, items: {type: number, exclusiveMinimum: 0}, maxItems: 1024}
  edge_scaling:
    description: The 13 superedge features' training mean and deviation.
    type: object
    additionalProperties: false
    required: [mean, std]
    properties:
      mean: {type: array, items: {type: number}, minItems: 13, maxItems: 13}
      std: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 13, maxItems: 13}
  offset:
    description: The training tiles' offset (metres), the model's frame.
    type: array
    items: {type: number, minimum: -1.0e+9, maximum: 1.0e+9}
    minItems: 3
    maxItems: 3
  class_weights:
    type: object
    additionalProperties: false
    required: [formula, eps, weights, superpoint_counts]
    properties:
      formula: {enum: [median_frequency, inverse_frequency, inverse_log, none]}
      eps: {type: number, exclusiveMinimum: 0}
      weights: {$ref: "#/$defs/numbers"}
      superpoint_counts: {$ref: "#/$defs/counts"}
  train_points: {$ref: "#/$defs/count"}
  train_superpoints: {$ref: "#/$defs/count"}
