$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss Chapter 3 grid (config key `range`)
description: >
  Range-image networks x datasets x (width, segment size, bands), thesis Chapter 3. Validated at
  start-up by pcss.workflow.validate_config (this schema, defaults filled) and
  pcss.range.plan.RangePlan (cross-checks against the run's datasets, splits and feature specs,
  the networks' names and the training settings). Jobs: workflow/rules/range.smk.
type: object
additionalProperties: false
required: [experiments]
$defs:
  network:
    description: >
      Options of one network (pcss.range.networks.build_network): base_channels scales every
      layer's width (64 = the architecture as published; the demo runs 8-16; the SqueezeSeg
      networks need an even value, SalsaNext one divisible by 4; at most 512, as a model's sidecar
      may hold: range_model.schema.yaml). loss and class_weights
      replace the network's own (SqueezeSegV2: focal; SalsaNext: cross_entropy+lovasz with
      inverse_frequency weights; the others: cross_entropy with `range: class_weights`).
      label names the entry in tables (default: the architecture's name).
    type: object
    additionalProperties: false
    properties:
      network: {$ref: "#/$defs/architecture"}
      label: {$ref: "#/$defs/label"}
      base_channels: {type: integer, minimum: 1, maximum: 512}
      loss: {$ref: "#/$defs/loss"}
      class_weights: {$ref: "#/$defs/class_weights"}
  squeezesegv2:
    description: >
      SqueezeSegV2's options: those of every network, and its recurrent CRF (off by default;
      crf_iterations mean-field steps; it reads x, y, z from the first three bands).
    type: object
    additionalProperties: false
    properties:
      network: {$ref: "#/$defs/architecture"}
      label: {$ref: "#/$defs/label"}
      base_channels: {type: integer, minimum: 1, maximum: 512}
      loss: {$ref: "#/$defs/loss"}
      class_weights: {$ref: "#/$defs/class_weights"}
      crf: {type: boolean}
      crf_iterations: {type: integer, minimum: 1, maximum: 16}
  architecture:
    description: The network a variant entry builds (an entry named after one of the six builds that one).
    enum: [unet, segnet, segunet3d, squeezesegv2, pointseg, salsanext]
  label: {type: string, minLength: 1}
  variant:
    description: >
      A second entry of one architecture under a name of its own, with other options, e.g.
      `squeezesegv2_crf: {network: squeezesegv2, crf: true, label: SqueezeSegV2 + CRF}`: its
      jobs and result paths take that name, its tables' column the label.
    type: object
    required: [network]
    if: {properties: {network: {const: squeezesegv2}}}
    then: {$ref: "#/$defs/squeezesegv2"}
    else: {$ref: "#/$defs/network"}
  loss:
    description: >
      cross_entropy (eq. 3.14), focal (Lin et al. 2017, gamma 2: SqueezeSegV2's) or
      cross_entropy+lovasz (SalsaNext's: weighted cross-entropy plus the Lovasz-softmax).
    enum: [cross_entropy, focal, cross_entropy+lovasz]
  class_weights:
    enum: [median_frequency, inverse_frequency, inverse_log, none]
  bands:
    description: >
      xyz (the thesis's "without features": 3 bands), features (xyz + the seven eigen features of
      eqs. 3.5-3.11: 10 bands), or an explicit list of band names (pcss.range.bands.BANDS: x, y,
      z, range, intensity, linearity, planarity, sphericity, omnivariance, anisotropy,
      eigenentropy, surface_variation, normal_angle). A mask band of the empty pixels is
      appended to every set.
    oneOf:
      - {enum: [xyz, features]}
      - {type: array, items: {type: string}, minItems: 1, uniqueItems: true}
  width: {enum: [512, 1024, 2048], description: "Image width (the thesis: 64 x 512, 1024, 2048)."}
  segment:
    description: >
      The thesis's "segment size": the minimum number of neighbours of a point's feature
      neighbourhood, searched from `search` metres (feature spec m<segment>-d<search>).
    type: integer
    minimum: 3
properties:
  networks:
    description: >
      The networks of the grid and their options, by name: unet, segnet, segunet3d and the
      range-image baselines squeezesegv2, pointseg, salsanext, and any named variant of them
      (another name with `network:`; a name is a path component: lower case, digits, _).
      Default: the six at the published width.
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
    additionalProperties: {$ref: "#/$defs/variant"}
    properties:
      unet: {$ref: "#/$defs/network"}
      segnet: {$ref: "#/$defs/network"}
      segunet3d: {$ref: "#/$defs/network"}
      squeezesegv2: {$ref: "#/$defs/squeezesegv2"}
      pointseg: {$ref: "#/$defs/network"}
      salsanext: {$ref: "#/$defs/network"}
    default: {unet: {}, segnet: {}, segunet3d: {}, squeezesegv2: {}, pointseg: {}, salsanext: {}}
  training:
    description: >
      The one training loop's settings (pcss.train.TrainConfig keys: epochs, optimizer, lr,
      momentum, weight_decay, lr_decay, steps_per_epoch, seed, device, amp, grad_clip,
      num_workers, threads). Default: the thesis's (section 3.5): 20 epochs of SGD, momentum
      0.9, initial learning rate 0.001. The batch size is `batch_size`, per width.
    type: object
    default: {epochs: 20, optimizer: sgd, lr: 0.001, momentum: 0.9}
  batch_size:
    description: >
      Batch size per image width, e.g. {512: 16, 1024: 8, 2048: 4} (the thesis's; checked by
      pcss.range.plan: every width of the grid needs one, each a positive integer).
    type: object
    default: {512: 16, 1024: 8, 2048: 4}
  threads:
    description: >
      CPU threads of a training or evaluation job (torch.set_num_threads; a GPU job needs few).
      On a shared machine keep it at most the free cores: torch's threads spin while they wait,
      and two threads on one free core were measured ten times slower than one.
    type: integer
    minimum: 1
    default: 2
  class_weights:
    description: >
      The weights w_i of eq. 3.14's weighted cross-entropy, from the training split's labelled
      point counts (pcss.train.class_weights): median_frequency (median(f) / f, the class
      balancing of MATLAB's semantic-segmentation examples; the thesis ran MATLAB),
      inverse_frequency (1 / (f + 0.001), RangeNet++ and SalsaNext), inverse_log
      (1 / ln(1.02 + f), ENet) or none. For every network without its own formula (SalsaNext
      keeps its inverse_frequency unless `networks: salsanext: class_weights` says otherwise).
    $ref: "#/$defs/class_weights"
    default: median_frequency
  normalisation:
    description: >
      How bands are standardised: train (each band's mean and standard deviation over the
      training frames' filled pixels, stored with the model) or per_frame (each frame with its
      own statistics: density-dependent features shift between sensors and scenes).
    enum: [train, per_frame]
    default: train
  augment:
    description: >
      Training-time augmentation of the range images: flip (mirror about the sensor's x axis,
      y negated) and rotate (a random yaw: the columns rolled, x and y rotated with them),
      each with probability 0.5, seeded per (epoch, frame).
    type: object
    additionalProperties: false
    properties:
      flip: {type: boolean, default: true}
      rotate: {type: boolean, default: true}
    default: {flip: true, rotate: true}
  postprocess:
    description: >
      Back to points: every point takes its pixel's prediction; knn (RangeNet++'s) then lets each
      point vote among the k nearest in range of a window around its pixel. The metrics are
      those of `use`; both are recorded.
    type: object
    additionalProperties: false
    properties:
      use: {enum: [knn, none], default: knn}
      k: {type: integer, minimum: 1, default: 5}
      window: {type: integer, minimum: 1, default: 5}
      sigma: {type: number, exclusiveMinimum: 0, default: 1.0}
      cutoff: {type: number, exclusiveMinimum: 0, default: 1.0}
    default: {use: knn, k: 5, window: 5, sigma: 1.0, cutoff: 1.0}
  figure_frames:
    description: Test frames per (dataset, variant) rendered in Figures 3.6-3.9 (the first ones of the split).
    type: integer
    minimum: 0
    default: 1
  experiments:
    description: >
      One entry per dataset of the run. The grid is the thesis's: a default setting (width,
      segment, bands) and, around it, one-factor sweeps (Tables 3.1-3.2 vary the width,
      3.3-3.4 the segment size, 3.5-3.6 the bands, each at the other two's defaults). One model
      per (dataset, network, setting), evaluated on points of the test split.
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [train, test, default]
      properties:
        train:
          description: The splits whose frames train.
          type: array
          items: {type: string}
          minItems: 1
          uniqueItems: true
        val:
          description: >
            The split that picks the best epoch (never the test split). null: training frames
            are held back for it (pcss.range.validation): whole sequences where the training
            splits hold two or more, else the last `val_fraction` of the one sequence's frames as
            one block, `val_gap` frames away from any training frame (neighbouring frames of a
            drive are near-duplicates: a random sample of them would validate on seen scenes).
          type: [string, "null"]
          default: null
        val_fraction:
          description: The share of the training frames held back when there is no val split.
          type: number
          exclusiveMinimum: 0
          exclusiveMaximum: 1
          default: 0.1
        val_gap:
          description: >
            One sequence only: the scan numbers between the last training frame and the first
            validation frame, which train on nothing.
          type: integer
          minimum: 0
          default: 10
        test:
          description: The split the metrics are computed on (points, one confusion matrix).
          type: string
        height:
          description: >
            Image rows (the thesis's 64 for every sensor, the 40-line SemanticPOSS included; at
            most 256, as a model's sidecar may hold: range_model.schema.yaml).
          type: integer
          minimum: 1
          maximum: 256
          default: 64
        pixel_grid:
          description: >
            angles: rows and columns from each point's pitch and yaw (eqs. 3.1-3.2, the sensor's
            field of view from the registry entry's `projection`); sensor: the frame's own ring and
            column (ordered sensors such as RELLIS-3D's Ouster; the registry entry's read.grid).
          enum: [angles, sensor]
          default: angles
        search:
          description: The neighbourhood's starting radius in metres (the thesis's 0.5 m).
          type: number
          exclusiveMinimum: 0
          default: 0.5
        default:
          description: The default setting (the thesis's SemanticPOSS 1024 / 50 / features, RELLIS-3D 512 / 50 / features).
          type: object
          additionalProperties: false
          required: [width, segment, bands]
          properties:
            width: {$ref: "#/$defs/width"}
            segment: {$ref: "#/$defs/segment"}
            bands: {$ref: "#/$defs/bands"}
        sweep:
          description: The values each factor takes, one at a time, with the other two at the default.
          type: object
          additionalProperties: false
          properties:
            width: {type: array, items: {$ref: "#/$defs/width"}, uniqueItems: true}
            segment: {type: array, items: {$ref: "#/$defs/segment"}, uniqueItems: true}
            bands: {type: array, items: {$ref: "#/$defs/bands"}}
          default: {}
        networks:
          description: A subset of `networks` for this dataset (default all of them).
          type: array
          items: {type: string}
          minItems: 1
          uniqueItems: true
        report:
          description: >
            The thesis tables this dataset's results fill: none, or the dataset whose layout it
            takes (semanticposs: Tables 3.1, 3.3, 3.5, 3.7; rellis3d: 3.2, 3.4, 3.6, 3.8). Default:
            the dataset's own when it is one of the two, else semanticposs's layout (a demo).
          enum: [semanticposs, rellis3d, none]
