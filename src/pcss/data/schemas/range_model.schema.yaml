$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss range-image network sidecar ("kind" "range-image network")
description: >
  The keys pcss.range.training.train_network writes beside every torch model's
  (torch_model.schema.yaml, merged by pcss.train.sidecars.sidecar_schema). The bounds keep what
  loading and labelling allocate sane: the image size, the channels (base_channels scales every
  width: 64 is the published architecture), the CRF's steps and the KNN post-processing.
  pcss.range.evaluation.check_range_sidecar checks what must agree (in_channels = the bands +
  the mask, n_classes = the class names = the raw label codes = the class weights and pixel
  counts, statistics for every band and of some training pixel, the image size, the sensor
  grid's rings, the feature spec).
required: [entry, bands, mask_band, normalisation, projection, feature_spec, sensor_grid, label_codes, loss,
           class_weights, setting, setting_label, train_frames, val_frames]
properties:
  kind: {const: range-image network}
  architecture:
    description: pcss.range.networks.build_network's arguments (network_options of the range config).
    type: object
    additionalProperties: false
    required: [network, in_channels, n_classes]
    properties:
      network: {enum: [unet, segnet, segunet3d, squeezesegv2, pointseg, salsanext]}
      in_channels: {type: integer, minimum: 2, maximum: 14}
      n_classes: {type: integer, minimum: 1, maximum: 1024}
      base_channels: {type: integer, minimum: 1, maximum: 512}
      pad_mode: {enum: [zeros, reflect, replicate, circular]}
      crf: {type: boolean}
      crf_iterations: {type: integer, minimum: 1, maximum: 16}
      dropout: {type: number, minimum: 0, exclusiveMaximum: 1}
  entry: {$ref: "#/$defs/text"}
  bands:
    type: array
    items: {$ref: "#/$defs/band"}
    minItems: 1
    uniqueItems: true
  mask_band:
    description: The mask of the empty pixels, appended to every image's bands (pcss.range.bands.normalise).
    const: true
  normalisation:
    type: object
    additionalProperties: false
    required: [mode, stats]
    properties:
      mode: {enum: [train, per_frame]}
      stats:
        description: pcss.range.bands.BandStats.to_dict of the training frames (null per frame).
        type: [object, "null"]
        additionalProperties: false
        required: [names, count, mean, std, m2]
        properties:
          names: {type: array, items: {$ref: "#/$defs/band"}, uniqueItems: true, maxItems: 13}
          count: {$ref: "#/$defs/counts"}
          mean: {$ref: "#/$defs/optional_numbers"}
          std: {$ref: "#/$defs/spreads"}
          m2: {$ref: "#/$defs/spreads"}
  projection:
    description: pcss.range.projection's to_dict (angles, spherical; sensor, the sensor's own grid).
    type: object
    additionalProperties: false
    required: [kind, height, width]
    properties:
      kind: {enum: [angles, sensor]}
      height: {type: integer, minimum: 1, maximum: 256}
      width: {type: integer, minimum: 1, maximum: 8192}
      fov_up: {type: number, minimum: -90, maximum: 90}
      fov_down: {type: number, minimum: -90, maximum: 90}
      rings: {type: integer, minimum: 1, maximum: 256}
      columns: {type: integer, minimum: 1, maximum: 65536}
    if: {properties: {kind: {const: sensor}}}
    then: {required: [rings, columns]}
    else: {required: [fov_up, fov_down]}
  feature_spec: {$ref: "#/$defs/neighbourhood"}
  sensor_grid:
    description: How a raw scan's points form rings and columns (the registry's read.grid), or null.
    type: [object, "null"]
    additionalProperties: false
    required: [rings, columns]
    properties:
      rings: {type: integer, minimum: 1, maximum: 256}
      columns: {type: integer, minimum: 1, maximum: 65536}
      order: {enum: [column_major, row_major]}
  label_codes:
    description: >
      The raw label id of each class, or null: each class's own (the lowest raw id of its
      class), written as the semantic id, the low 16 bits of a .label file's uint32 (the high 16
      are the instance).
    type: [array, "null"]
    items: {type: integer, minimum: 0, maximum: 65535}
    maxItems: 1024
    uniqueItems: true
  loss: {enum: [cross_entropy, focal, cross_entropy+lovasz]}
  class_weights:
    type: object
    additionalProperties: false
    required: [formula, weights, pixel_counts]
    properties:
      formula: {enum: [median_frequency, inverse_frequency, inverse_log, none]}
      weights: {type: array, items: {type: number, minimum: 0}, maxItems: 1024}
      pixel_counts: {$ref: "#/$defs/counts"}
  setting: {$ref: "#/$defs/text"}
  setting_label: {$ref: "#/$defs/text"}
  train_frames: {$ref: "#/$defs/count"}
  val_frames: {$ref: "#/$defs/count"}
  postprocess:
    description: The KNN post-processing of pcss label-frames (pcss.range.scans; default k 5, window 5).
    type: object
    additionalProperties: false
    properties:
      use: {enum: [knn, none]}
      k: {type: integer, minimum: 1, maximum: 64}
      window: {type: integer, minimum: 1, maximum: 31}
      sigma: {type: number, exclusiveMinimum: 0, maximum: 100}
      cutoff: {type: number, exclusiveMinimum: 0, maximum: 1000}
$defs:
  band:
    enum: [x, y, z, range, intensity, linearity, planarity, sphericity, omnivariance, anisotropy,
           eigenentropy, surface_variation, normal_angle]
  optional_numbers: {type: array, items: {type: [number, "null"]}, maxItems: 13}
  spreads:
    description: A band's standard deviation or sum of squared deviations (null where undefined).
    type: array
    items: {type: [number, "null"], minimum: 0}
    maxItems: 13
