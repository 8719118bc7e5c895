# The embedded demo: runs end to end on synthetic scenes, and on the four real samples where their
# files are ($PCSS_SHARED_DATA, else resources/samples; `snakemake samples` fetches them), with no
# download and no network. An absent sample's jobs are left out, with one line saying so.
seed: 42
datasets_root: resources/datasets
# One thread per feature job: the demo's tiles take a second or two, most of it the job's start,
# so two single-threaded jobs at a time keep 2 cores busier than one job on two threads (the
# tables are the same, bit for bit, whatever the thread count; measured in issue 25).
threads: {features: 1}

synthetic:
  als: {}      # defaults of pcss.datasets.synthetic.AlsConfig (about 20 points/m²)
  mls: {}      # defaults of MlsConfig (about 1000 points/m² near the track)
  frames: {}   # defaults of FramesConfig (64 beams, +3°..-25°, 2048 azimuth steps)

datasets:
  synthetic_als: {}
  synthetic_mls: {}
  synthetic_frames: {}
  autzen: {}
  oakland_sample: {}
  rellis3d_sample: {}
  semantickitti_sample: {}

# Feature tables per dataset and neighbourhood spec: the Chapter 2 radii on the airborne data,
# Chapter 4's 100 nearest within 0.5 m on the street data.
features:
  synthetic_als: [r0.5-1-1.5-2-3]
  autzen: [r0.5-1-1.5-2-3]
  synthetic_mls: [k100-d0.5]
  oakland_sample: [k100-d0.5]
  synthetic_frames: [m50-d0.5]      # Chapter 3's neighbourhood: at least 50 points, from 0.5 m

# Chapter 4's feature ranking, selection and subsets (schema pcss/data/schemas/ranking.schema.yaml):
# scored on the training split's core points, subset tables written for every split.
ranking:
  # one thread: a 2-thread job waits for both cores, which the trainings beside it never leave
  # free at once, so the ranking (and the RandLA-Net trainings after it) would start last
  threads: 1
  datasets:
    synthetic_mls: {subsets: synthetic_mls, score_on: [train], materialise: [train, test]}
    oakland_sample: {subsets: oakland_sample, score_on: [train], materialise: [train, test]}

# Chapter 2 (pcss.classic; pcss/data/schemas/classic.schema.yaml): the eight classifiers x three
# or four supports, demo-sized: 20,000 training points per support (the thesis: 970,000), 50 trees,
# MLP stopped after 50 epochs. Tables 2.3-2.9 and Figures 2.6-2.16 in their demo variants go to
# results/report/chapter2/ (synthetic test_area1 / test_area2 in the layout of Dublin City's
# Tables 2.3 / 2.4, Autzen in Oakland3D's Table 2.6 / 2.8: pcss.report.tables.DEFAULT_SECTIONS).
classic:
  classifiers:
    lda: {}
    rf: {n_estimators: 50}
    gnb: {}
    lr: {}
    mlp: {max_iter: 50}
    dt: {}
    svm: {}
    knn: {}
  experiments:
    # The synthetic block is split along x (train, test_area1, test_area2) on terrain that
    # rises 1.5 m per 100 m in x, so test_area2's ground lies higher than any ground in the
    # training part. Height (the thesis's absolute z, Table 2.2) then separates the classes
    # in training and misleads the trees there (RF, DT well below the linear models in
    # Table 2.4's demo variant): a property of that feature, shown, not tuned away.
    synthetic_als:
      train: train
      test: [test_area1, test_area2]
      neighbourhood: r0.5-1-1.5-2-3
      # three of the five supports (the features of all five come from one search; Autzen below
      # runs four): the demo's 15 minutes on 2 cores hold every stage, Chapter 3's six and
      # Chapter 4's RandLA-Net included, only with a trimmed grid
      supports: [0.5, 1, 3]
      sample: 20000
      # The comparison: the same experiment with height above a ground model fitted to each
      # split (pcss.features.ground) in place of absolute z, at one support, three classifiers
      # (results under synthetic_als+above_ground/, table settings_synthetic_als_test_area2).
      variants:
        above_ground: {height: above_ground, supports: [1], classifiers: [lda, rf, dt]}
      # Which setting Tables 2.3 and 2.4 show is chosen on a validation block of the training
      # split, not on the test areas (`choose`, its defaults: RF at R1 on the training split less
      # its far 20 % along the main axis and a 6 m buffer, scored on that 20 %: seconds;
      # results/choice/synthetic_als.json). The variant above runs at one support only: it is
      # scored there but cannot fill the tables, which show the default and say so.
    # Autzen, the registry's spatial split (the built-in autzen.yaml): train on x < 636700 ft
    # (the western 72,000 points), test on x >= 636700 ft (the eastern 38,000). R0.5 is left out
    # as the thesis left it out on Vaihingen: at Autzen's ~2 points/m², 96% of the test points
    # have too few neighbours within 0.5 m for their features to be defined.
    autzen:
      train: train
      test: [test]
      neighbourhood: r0.5-1-1.5-2-3
      supports: [1, 1.5, 2, 3]
      sample: 20000
      # The comparison: each split's columns standardised with that split's own statistics
      # (pcss.classic.normalise) in place of the train-fitted scaler, at one support.
      variants:
        per_cloud: {normalisation: per_cloud_zscore, supports: [1], classifiers: [lda, lr, rf]}
      # chosen alike on a block of the training split (RF at R1.5; results/choice/autzen.json)
  # RF importance per support: impurity, and permutation on 10,000 test points, 3 shuffles each
  importance: {n_repeats: 3, sample_size: 10000}

# Chapter 3 (pcss.range; pcss/data/schemas/range.schema.yaml): U-Net, SegNet and SegUNet3D on
# the synthetic 64-beam frames at one width and one segment size, demo-sized: the architectures
# as published at an eighth of their width (8 base channels instead of 64), 8 epochs of 20 steps
# of 2 images (the thesis: 20 epochs over every training frame, batch 16 at this width). The four
# frames of sequence 02 validate (pick the best epoch). Tables 3.1, 3.3, 3.5 and 3.7 (this
# dataset in SemanticPOSS's layout: the published values beside this run's) and Figures 3.6-3.7
# go to results/report/chapter3/synthetic_frames/.
range:
  threads: 1       # one per job, two jobs at a time on 2 cores (see the schema: torch threads spin)
  networks:
    unet: {base_channels: 8}
    segnet: {base_channels: 8}
    segunet3d: {base_channels: 8}
    squeezesegv2: {base_channels: 8}     # reference losses (focal; CE + Lovász); no CRF, as the thesis (thesis.yaml: why)
    pointseg: {base_channels: 8}
    salsanext: {base_channels: 8}
  # Adam at 0.003 in place of the thesis's SGD at 0.001: a few hundred steps from scratch are far
  # too few for SGD to train the 26-layer SegNet (measured: OA 0.22 on the test frames, below
  # the 0.33 of the majority class; with Adam 0.53-0.66)
  training: {epochs: 8, steps_per_epoch: 20, optimizer: adam, lr: 0.003}
  batch_size: {512: 2}
  experiments:
    synthetic_frames:
      train: [train]
      val: val        # sequence 02, a stretch of the street of its own (its registry entry)
      test: test
      default: {width: 512, segment: 50, bands: features}

# Chapter 4, second half (pcss.points; pcss/data/schemas/points.schema.yaml): RandLA-Net trained
# on three of the synthetic street's subsets (the ranking stage's tables above): D1 = xyz only,
# D3 = xyz + every geometric feature, D9 = xyz + RGB + the Chi2 selection (the thesis's best
# Toronto-3D subset is T_9, the same terms). Demo size: batches of 4 samples of 4,096 points (the
# thesis: 2 of 65,536; measured: 2 of 8,192 left D3's OA between 0.38 and 0.81 by seed, 4 of 4,096
# gave 0.88-0.89 and a faster step), layer widths 8-128 (16-512), a 0.1 m grid (0.05 m), 12 epochs
# of 10 steps (200 of 50),
# Adam at 0.01, batch norm statistics that follow the data within so few steps (bn_momentum
# 0.1; the reference's 0.01 needs thousands), and ENet's bounded class weights 1 / ln(1.02 + f)
# in place of Open3D-ML's 1 / (f + 0.02) (up to 40x here: in 120 steps the xyz-only model then
# labelled the road as the rare sidewalk, OA 0.28 against the majority class's 0.39; with
# inverse_log 0.74, its mIoU and mean accuracy higher too).
# Superpoint Graph on the same subsets, at its reference's widths: 0.1 m voxels (0.05) and
# reg_strength 0.1 (the outdoor 0.8), chosen on the training split alone (at 0.8 the clean
# synthetic street is cut into 49 superpoints, oracle OA 0.931, too few for a validation region
# to hold whole ones; at 0.1 into 280, 0.963; at 0.03 into 1,009, 0.966, for 3.5x the
# superpoints to embed; counted before the cut pursuit's retries in pieces, after which the
# test split holds 113 superpoints at 0.1, oracle OA 0.967), 100 epochs of one step of two
# graphs (500), 3 test draws averaged (10).
# Tables 4.1 / 4.2 (this dataset in Toronto-3D's layout) and Figures 4.5 / 4.6 go to
# results/report/chapter4/synthetic_mls/.
points:
  threads: 1
  networks:
    randlanet: {dims: [8, 16, 32, 64, 128], bn_momentum: 0.1}
    spg:
      partition: {voxel: 0.1, reg_strength: 0.1}
      sampling: {test_samples: 3}
      training: {epochs: 100}
  sampling: {num_points: 4096, grid: 0.1}
  training: {epochs: 12, steps_per_epoch: 10, optimizer: adam, lr: 0.01, lr_decay: 0.95}
  batch_size: 4
  class_weights: inverse_log
  experiments:
    synthetic_mls:
      train: [train]
      test: test
      subsets: [D1, D3, D9]
