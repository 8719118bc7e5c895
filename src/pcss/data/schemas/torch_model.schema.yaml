$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss torch model sidecar (MODEL.json beside MODEL.safetensors), the keys of every kind
description: >
  What pcss.train.model_files (the format keys) and pcss.train.publish.train_model (the kind,
  the architecture record, the training record) write into every torch model's sidecar. A
  sidecar is input: a file can be edited or crafted, and it decides how much memory and time
  loading and prediction take, so every key is known, typed and bounded before anything is built
  from it. A kind's own schema (point_model, range_model) adds its keys and says what its
  architecture holds; pcss.train.sidecars.sidecar_schema merges the two (properties, required
  keys, the conditions of allOf, $defs), and no other key is allowed. Integers must be written
  as integers and numbers be finite (pcss.schema.validate_against, strict). A model pcss did not train but imported (a
  kind's `imported` key: point_model.schema.yaml) has no training record: pcss knows its
  weights, not how they were trained.
type: object
additionalProperties: false
required: [format, format_version, pcss_version, torch_version, weights_sha256, kind, dataset, architecture,
           class_names, ignore_index, parameters]
allOf:
  - if: {not: {required: [imported]}}
    then: {required: [training, best_epoch, best_val_miou, epochs_trained, train_seconds, validation]}
properties:
  format: {const: pcss-torch-model}
  format_version: {type: integer, minimum: 1}
  pcss_version: {$ref: "#/$defs/text"}
  torch_version: {$ref: "#/$defs/text"}
  weights_sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
  kind: {$ref: "#/$defs/text"}
  dataset: {$ref: "#/$defs/text"}
  architecture:
    description: The network's record (its builder's arguments); the kind's schema says which keys.
    type: object
  class_names: {$ref: "#/$defs/class_names"}
  ignore_index: {type: integer, minimum: -1, maximum: -1}
  training:
    description: >
      The training settings (pcss.train.TrainConfig.to_dict, every field; lr_steps and
      grad_clip_value came later and may be absent from the models of an earlier pcss).
    type: object
    additionalProperties: false
    required: [epochs, optimizer, lr, momentum, weight_decay, lr_decay, batch_size, steps_per_epoch, seed,
               device, amp, grad_clip, num_workers, threads, channels_last]
    properties:
      epochs: {type: integer, minimum: 1}
      optimizer: {enum: [sgd, adam]}
      lr: {type: number, exclusiveMinimum: 0}
      momentum: {type: number, minimum: 0, exclusiveMaximum: 1}
      weight_decay: {type: number, minimum: 0}
      lr_decay: {type: number, exclusiveMinimum: 0, maximum: 1}
      lr_steps: {type: array, maxItems: 1000, items: {type: integer, minimum: 1}}
      batch_size: {type: integer, minimum: 1}
      steps_per_epoch: {type: [integer, "null"], minimum: 1}
      seed: {type: integer, minimum: 0}
      device: {type: string, pattern: "^(auto|cpu|cuda(:[0-9]{1,3})?)$"}
      amp: {type: boolean}
      grad_clip: {type: [number, "null"], exclusiveMinimum: 0}
      grad_clip_value: {type: [number, "null"], exclusiveMinimum: 0}
      num_workers: {type: integer, minimum: 0}
      threads: {type: [integer, "null"], minimum: 1}
      channels_last: {type: boolean}
  parameters: {$ref: "#/$defs/count"}
  best_epoch: {type: [integer, "null"], minimum: 0}
  best_val_miou: {type: [number, "null"], minimum: 0, maximum: 1}
  epochs_trained: {$ref: "#/$defs/count"}
  train_seconds: {type: number, minimum: 0}
  validation:
    description: >
      What chose the best epoch: a split (points: source, val_points; range: manifest, frames), a
      region of the training cloud (pcss.points.validation, pcss.datasets.regions) or held-out
      frames (pcss.range.validation); patches: the point network's validation patches.
    type: object
    additionalProperties: false
    required: [mode]
    properties:
      mode: {$ref: "#/$defs/text"}
      source: {$ref: "#/$defs/text"}
      manifest: {$ref: "#/$defs/text"}
      region: {$ref: "#/$defs/text"}
      fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      buffer_m: {type: number, minimum: 0}
      axis: {type: array, items: {type: number}, maxItems: 3}
      from_m: {type: number}
      extent_m: {type: number, minimum: 0}
      val_points: {$ref: "#/$defs/count"}
      block_points: {$ref: "#/$defs/count"}
      train_points: {$ref: "#/$defs/count"}
      buffer_points: {$ref: "#/$defs/count"}
      left_out_points: {$ref: "#/$defs/count"}
      val_superpoints: {$ref: "#/$defs/count"}
      patches: {$ref: "#/$defs/count"}
      gap_frames: {$ref: "#/$defs/count"}
      train_frames: {$ref: "#/$defs/count"}
      frames: {type: array, items: {$ref: "#/$defs/text"}, maxItems: 1000000}
      sequences: {type: array, items: {$ref: "#/$defs/text"}, maxItems: 100000}
$defs:
  text: {type: string, maxLength: 4096}
  name: {type: string, minLength: 1, maxLength: 200}
  count: {type: integer, minimum: 0}
  class_names:
    type: array
    items: {$ref: "#/$defs/name"}
    minItems: 1
    maxItems: 1024
  numbers: {type: array, items: {type: number}, maxItems: 1024}
  counts: {type: array, items: {$ref: "#/$defs/count"}, maxItems: 1024}
  neighbourhood:
    description: >
      A neighbourhood spec (pcss.features.neighbourhoods: r0.5-1, k100-d0.5, m30-d0.5); its
      count and distances are bounded by pcss.train.sidecars.check_neighbourhood.
    type: string
    maxLength: 200
