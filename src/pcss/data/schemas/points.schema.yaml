$schema: "https://json-schema.org/draft/2020-12/schema"
title: pcss Chapter 4 point networks (config key `points`)
description: >
  RandLA-Net trained per (dataset, feature subset), thesis Chapter 4 (sections 4.4.4, 4.5). The
  subsets are the ranking stage's (config `ranking`, the dataset's subsets file: T1..T10,
  S1..S5, P1..P10). Validated at start-up by pcss.workflow.validate_config (this schema,
  defaults filled) and pcss.points.plan.PointsPlan (cross-checks against the ranking stage:
  the dataset ranks, the subsets exist, the splits are materialised). Jobs:
  workflow/rules/points.smk.
type: object
additionalProperties: false
required: [experiments]
properties:
  networks:
    description: >
      The point networks and their options: randlanet (RandLA-Net) and spg (Superpoint Graph).
      Default: RandLA-Net alone, as Open3D-ML's Toronto-3D configuration. The top-level sampling,
      training, batch_size and class_weights are RandLA-Net's; Superpoint Graph has its own under
      networks/spg.
    type: object
    minProperties: 1
    additionalProperties: false
    properties:
      randlanet:
        type: object
        additionalProperties: false
        properties:
          dims:
            description: Each encoder layer's output width (doubled inside the block, as in the paper); one per sampling ratio.
            type: array
            items: {type: integer, minimum: 2, maximum: 2048, multipleOf: 2}
            minItems: 1
            maxItems: 8
            default: [16, 64, 128, 256, 512]
          feature_dim: {type: integer, minimum: 1, maximum: 1024, default: 8, description: The first fully connected layer's width.}
          dropout: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.5}
          bn_momentum:
            description: >
              Batch norm's running-statistics update weight (torch convention). The reference's 0.01
              suits thousands of steps; a short training (the demo) wants 0.1.
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.01
        default: {}
      spg:
        description: >
          Superpoint Graph (Landrieu and Simonovsky 2018; pcss.points.spg_jobs): the partition of
          every split it reads (once per split, shared by the subsets), the superedges, the
          superpoint and graph draws, and its own training. Defaults: the reference's outdoor
          (Semantic3D) settings, and the thesis's training (500 epochs of 1 iteration, learning
          rate 0.01, batch 2) with the reference's steps (x0.7 after epochs 350, 400, 450) and
          element-wise gradient clipping at 1.
        type: object
        additionalProperties: false
        properties:
          iterations: {type: integer, minimum: 0, maximum: 100, default: 10, description: GRU message-passing steps.}
          partition:
            description: >
              The l0 cut pursuit's input (pcss.points.partition): voxel (m), the neighbours of the
              geometric features and of the adjacency graph, the weight of verticality, and
              reg_strength (the contour penalty: larger, fewer and larger superpoints).
            type: object
            additionalProperties: false
            properties:
              voxel: {type: number, minimum: 0.001, maximum: 10, default: 0.05}
              k_geometric: {type: integer, minimum: 1, maximum: 200, default: 45}
              k_adjacency: {type: integer, minimum: 1, maximum: 100, default: 10}
              verticality_weight: {type: number, minimum: 0, maximum: 100, default: 2.0}
              reg_strength: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6, default: 0.8}
            default: {}
          adjacency:
            description: >
              How superpoints are linked: delaunay (the reference's: edges of the 3D Delaunay
              triangulation of the voxelised points) or knn (the 10-nearest-neighbour graph).
            enum: [delaunay, knn]
            default: delaunay
          sampling:
            description: pcss.points.spg_samples.SpgSampling (the reference's defaults).
            type: object
            additionalProperties: false
            properties:
              points: {type: integer, minimum: 1, maximum: 4096, default: 128}
              min_points: {type: integer, minimum: 1, maximum: 4096, default: 40}
              neighbourhoods: {type: integer, minimum: 0, maximum: 1000000, default: 100}
              order: {type: integer, minimum: 0, maximum: 100, default: 3}
              max_superpoints: {type: integer, minimum: 0, maximum: 1000000, default: 512}
              rotate: {type: boolean, default: true}
              jitter: {type: number, minimum: 0, maximum: 1, default: 0.01}
              jitter_clip: {type: number, minimum: 0, maximum: 1, default: 0.05}
              test_samples: {type: integer, minimum: 1, maximum: 100, default: 10}
            default: {}
          training:
            description: >
              pcss.train.TrainConfig keys, over Superpoint Graph's defaults (epochs 500,
              steps_per_epoch 1, adam, lr 0.01, lr_decay 0.7, lr_steps [350, 400, 450],
              grad_clip_value 1): a key given here replaces only that default.
            type: object
            default: {}
          batch_size: {type: integer, minimum: 1, default: 2, description: Graphs per batch.}
          class_weights:
            description: The cross-entropy's class weights over superpoints (none, the reference's).
            enum: [median_frequency, inverse_frequency, inverse_log, none]
            default: none
        default: {}
    default: {randlanet: {}}
  sampling:
    description: >
      The data loader's preparation (pcss.points.data.SamplingConfig): points per sample, k
      nearest neighbours per layer, the random sub-sampling ratios (one per layer), the grid
      sub-sampling cell (m), the training patch centre's noise (m, null: none), the test pass's
      stopping possibility, probability smoothing and patches per network call. Default:
      Open3D-ML's Toronto-3D values. The maxima are those a model's sidecar may hold
      (point_model.schema.yaml): a config cannot train a model that pcss then refuses to load.
    type: object
    additionalProperties: false
    properties:
      num_points: {type: integer, minimum: 1, maximum: 1048576, default: 65536}
      k: {type: integer, minimum: 1, maximum: 128, default: 16}
      ratios: {type: array, items: {type: integer, minimum: 1, maximum: 64}, minItems: 1, maxItems: 8,
               default: [4, 4, 4, 4, 2]}
      grid: {type: number, minimum: 0.001, maximum: 10, default: 0.05}
      noise: {type: [number, "null"], minimum: 0, maximum: 10, default: null}
      threshold: {type: number, minimum: 0.001, maximum: 10, default: 0.5}
      smoothing: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.95}
      recenter:
        description: >
          The axes (0 x, 1 y, 2 z) each patch is centred on: Open3D-ML's Toronto-3D
          configuration's `recenter: {dim: [0, 1, 2]}`. [0, 1] leaves absolute height in.
        type: array
        items: {enum: [0, 1, 2]}
        uniqueItems: true
        default: [0, 1, 2]
      normalize:
        description: >
          linear: each patch's coordinates divided by the largest side of its bounding box (its
          `normalize: {points: {method: linear}}`); none: metres.
        enum: [linear, none]
        default: linear
      inference_batch:
        description: >
          Test pass: patches per network call (each of num_points points). The patches and the
          order of their votes are those of one patch at a time, so the labels do not depend on
          it. A GPU wants large calls; on a CPU the time does not change with it (measured, issue
          23) and each patch more adds about 130 MB to the peak memory at 65,536 points.
        type: integer
        minimum: 1
        maximum: 256
        default: 4
    default: {}
  training:
    description: >
      The one training loop's settings (pcss.train.TrainConfig keys). Default: the thesis's
      (section 4.4.6: 200 epochs of 50 iterations, learning rate 0.001, batch 2) with
      Open3D-ML's Adam and exponential decay 0.99 per epoch.
    type: object
    default: {epochs: 200, steps_per_epoch: 50, optimizer: adam, lr: 0.001, lr_decay: 0.99}
  batch_size: {type: integer, minimum: 1, default: 2}
  threads:
    description: CPU threads of a training or evaluation job (see range/threads on oversubscription).
    type: integer
    minimum: 1
    default: 2
  class_weights:
    description: >
      The weights of the weighted cross-entropy, from the grid-subsampled training points'
      labels (pcss.train.class_weights). Default inverse_frequency with class_weight_eps 0.02:
      w = 1 / (f + 0.02), Open3D-ML's RandLA-Net loss.
    enum: [median_frequency, inverse_frequency, inverse_log, none]
    default: inverse_frequency
  class_weight_eps: {type: number, exclusiveMinimum: 0, default: 0.02}
  experiments:
    description: >
      One entry per dataset: its training and test splits and the subsets to train one model
      each on. Every split must be one the ranking stage materialises for the dataset.
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [train, test, subsets]
      properties:
        train: {type: array, items: {type: string}, minItems: 1, uniqueItems: true}
        val:
          description: >
            The split that picks the best epoch by mIoU (never the test split). null: a region
            of the training split validates (pcss.points.validation): the end of its longest
            horizontal extent holding `val_fraction` of the points, and no training point within
            `val_buffer` metres of it.
          type: [string, "null"]
          default: null
        val_fraction:
          type: number
          exclusiveMinimum: 0
          exclusiveMaximum: 1
          default: 0.1
        val_buffer:
          description: Metres between the validation region and the nearest training point.
          type: number
          minimum: 0
          default: 5.0
        test: {type: string}
        subsets:
          description: Subset names of the dataset's subsets file (T1..T10 ...); one model each.
          type: array
          items: {type: string}
          minItems: 1
          uniqueItems: true
        report:
          description: >
            The thesis tables this dataset fills: toronto3d (Tables 4.1 / 4.2, Figures 4.5 / 4.6),
            sztaki_citymls (4.3 / 4.4), paris_carla3d (4.5 / 4.6), or none. Default: the dataset's
            own layout when it has one, else Toronto-3D's (a demo).
          enum: [toronto3d, sztaki_citymls, paris_carla3d, none]
