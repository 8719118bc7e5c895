# The thesis's reproduction: the eight datasets of the thesis, every split of each, and the whole
# experiment grid: Chapter 2's classifiers, Chapter 3's range networks, Chapter 4's rankings,
# subsets and RandLA-Net (Superpoint Graph: published values only, for now). Run with
#   snakemake --configfile config/thesis.yaml --cores all --keep-going
# The raw data go to <datasets_root>/<name>/raw. Oakland is downloaded; the others need a person
# (registration, a password, or no known direct address): their download jobs stop with what to
# fetch, from where and where to put it, and --keep-going lets the other datasets run meanwhile.
# Already have the data? Point datasets_root (or PCSS_DATASETS_ROOT) at the folder holding
# <name>/raw and nothing is downloaded. docs/datasets.md has the details per dataset.
seed: 42
datasets_root: resources/datasets
# mirror: "https://data.example.org/pcss"   # a group's copy, laid out <mirror>/<dataset>/<archive>
download: {attempts: 5, backoff_s: 2, timeout_s: 60}

datasets:
  # Chapter 2: ALS / MLS, eight classifiers, building / vegetation / ground
  dublin_city: {splits: [train, test_area1, test_area2], class_map: three_class}
  vaihingen: {splits: [train, test], class_map: three_class}
  oakland: {splits: [train, val, test], class_map: three_class}
  # Chapter 3: range images
  semanticposs: {splits: [train, test], class_map: learning14}   # test = sequence 02 (see its entry: sources disagree)
  rellis3d: {splits: [train, val, test], class_map: learning14}
  # Chapter 4: feature selection for point networks
  toronto3d: {splits: [train, test], class_map: eight_class}
  sztaki_citymls: {splits: [train, val, test], class_map: thesis9}
  paris_carla3d: {splits: [train, test], class_map: thesis16}

# Feature tables per dataset and neighbourhood spec. Chapter 4 (ranking and subsets): the 100
# nearest points within 0.5 m on the three MLS datasets.
features:
  # Chapter 2: spheres of 0.5, 1, 1.5, 2 and 3 m (one neighbour search for all five)
  dublin_city: [r0.5-1-1.5-2-3]
  vaihingen: [r0.5-1-1.5-2-3]
  oakland: [r0.5-1-1.5-2-3]
  # Chapter 3: at least 30, 50 or 70 points from 0.5 m (the thesis's "segment size")
  semanticposs: [m30-d0.5, m50-d0.5, m70-d0.5]
  rellis3d: [m30-d0.5, m50-d0.5, m70-d0.5]
  toronto3d: [k100-d0.5]
  sztaki_citymls: [k100-d0.5]
  paris_carla3d: [k100-d0.5]

# Chapter 4's feature ranking (IG, Chi², ReliefF, RF importance), selection and subsets
# T1..T10, S1..S5, P1..P10 (pcss/data/subsets/<dataset>.yaml; schema pcss/data/schemas/ranking.schema.yaml).
# Scored on every core point of the training split; subset tables for every split.
ranking:
  threads: 8
  datasets:
    toronto3d: {subsets: toronto3d, score_on: [train], materialise: [train, test]}
    sztaki_citymls: {subsets: sztaki_citymls, score_on: [train], materialise: [train, val, test]}
    paris_carla3d: {subsets: paris_carla3d, score_on: [train], materialise: [train, test]}

# Chapter 2 (pcss.classic; schema pcss/data/schemas/classic.schema.yaml): the eight scikit-learn
# classifiers x the five supports x Dublin City (Area 1, Area 2), Vaihingen and Oakland3D;
# Tables 2.3-2.9 and Figures 2.6-2.16 in results/report/chapter2/, each value beside the
# thesis's (pcss/data/reference/). The thesis does not print its hyper-parameters ("optimized
# parameters ... unchanged during the study", section 2.4.11): these are the registry defaults
# (pcss.classic.classifiers), written out so that each can be changed here; a change reruns only
# that classifier's jobs and the tables and figures that read them.
classic:
  classifiers:
    lda: {solver: svd}
    rf: {n_estimators: 100}
    gnb: {}
    lr: {max_iter: 1000}
    mlp: {hidden_layer_sizes: [100], max_iter: 300}
    dt: {}
    svm: {loss: hinge}                          # linear SVM by SGD ("SGD" in Tables 2.3-2.6)
    knn: {n_neighbors: 5, weights: distance}    # "weighted in inverse proportion to their distance"
  experiments:
    # Each experiment runs all six settings, normalisation (train | per_cloud_zscore |
    # per_cloud_minmax) x height (absolute | above_ground, a ground model fitted to each split:
    # pcss.features.ground): its default under <dataset>/ and the other five as variants under
    # <dataset>+<variant>/, each variant's OA table beside the thesis's values and a settings
    # table per test area. Which one Tables 2.3-2.9 (and Figures 2.6-2.16) show is chosen on a
    # validation block of the training split, never on a test area (`choose`, its defaults
    # here: RF at R1.5, trained on the training split less its far 20 % along the main axis and
    # a 6 m buffer, scored on that 20 %; results/choice/<dataset>.json): the best validation OA,
    # ties to the thesis's reading (thesis_z); each table's caption names the setting and its
    # validation scores. The default is only the setting stored under <dataset>/: it chooses
    # nothing, and beats no other setting on a tie.
    #
    # History only, these chose nothing: the defaults below were first picked from measurements
    # on test splits (benchmarks/chapter2_fidelity.py prints them), the splits the report shows
    # beside the thesis, which is why the validation now chooses instead. Measured on test
    # splits: a train-fitted scaler trained on Oakland part3_an and tested on two other parts
    # of the release, LDA R1 80 %, per-cloud z-scores 96 %; Autzen west -> east, R1..R3, LDA
    # 89-93 % train-fitted, 79-84 % per-cloud; height above ground on Oakland part3_an cut with
    # a 10 m gap, RF 88.6 -> 99.4 % at R1 (train-fitted), 99.2 -> 99.4 % (per-cloud); Autzen RF
    # 90.9 -> 91.8 % (R1), 92.4 -> 93.8 % (R1.5), LDA within 0.5 points; the synthetic block's
    # test_area2 RF 80 -> 99.8 % at R1.
    #
    # 970,000 points drawn at random from the training area (section 2.4.1; its seed is not
    # known: ours is the run's). Which tiles form the training area, Area 1 and Area 2 is not
    # known either (pcss/data/datasets/dublin_city.yaml): the splits are whatever is put in
    # raw/train, raw/test_area1 and raw/test_area2.
    dublin_city:
      train: train
      test: [test_area1, test_area2]
      neighbourhood: r0.5-1-1.5-2-3
      sample: 970000
      normalisation: train
      height: above_ground
      ground: {max_window: 65}     # city blocks: the widest roof without ground beneath it
      variants: &als_variants
        thesis_z: {normalisation: train, height: absolute, label: "train-fitted scaling, absolute z (the thesis's reading)"}
        zscore_z: {normalisation: per_cloud_zscore, height: absolute}
        minmax_z: {normalisation: per_cloud_minmax, height: absolute}
        zscore_hag: {normalisation: per_cloud_zscore}
        minmax_hag: {normalisation: per_cloud_minmax}
    # All of the training part (736,646 points after the class reduction, Table 2.1). R0.5 is
    # not evaluated, as in the thesis ("most of the points in the support of R0.5 did not have
    # sufficient neighboring points", Table 2.5 prints "-").
    vaihingen:
      train: train
      test: [test]
      neighbourhood: r0.5-1-1.5-2-3
      supports: [1, 1.5, 2, 3]
      sample: null
      normalisation: train
      height: above_ground
      ground: {max_window: 65}
      variants: *als_variants
    # Trained on the training part (33,275 points, Table 2.1), tested on the testing part; the
    # validation part is converted but not used (the thesis used "training and testing parts").
    oakland:
      train: train
      test: [test]
      neighbourhood: r0.5-1-1.5-2-3
      sample: null
      normalisation: per_cloud_zscore
      height: above_ground
      variants:
        thesis_z: {normalisation: train, height: absolute, label: "train-fitted scaling, absolute z (the thesis's reading)"}
        train_hag: {normalisation: train}
        zscore_z: {normalisation: per_cloud_zscore, height: absolute}
        minmax_z: {normalisation: per_cloud_minmax, height: absolute}
        minmax_hag: {normalisation: per_cloud_minmax}

# Chapter 3 (pcss.range; schema pcss/data/schemas/range.schema.yaml): U-Net, SegNet and SegUNet3D
# as published (64 base channels) on SemanticPOSS and RELLIS-3D, the thesis's settings (section
# 3.5: 20 epochs, SGD momentum 0.9, initial learning rate 0.001, batch 16 / 8 / 4 at width 512 /
# 1024 / 2048) and its one-factor grid around each dataset's chosen setting (Tables 3.1-3.6:
# widths 512, 1024, 2048; segment sizes 30, 50, 70; bands without / with the seven eigen
# features), metrics on points of the test split. Tables 3.1-3.8 and Figures 3.6-3.9 go to
# results/report/chapter3/<dataset>/. Training jobs ask the SLURM profile for a GPU
# (gpu_resources()).
range:
  # The thesis's six: SegUNet3D and its two streams, and the range-image baselines, each trained
  # with its reference's loss (SqueezeSegV2: focal, gamma 2; SalsaNext: weighted CE with
  # 1 / (f + 0.001) plus Lovasz-softmax; the others: eq. 3.14 with `class_weights`). The thesis
  # trained all six with the same optimiser settings (section 3.5), as here.
  # SqueezeSegV2 without its recurrent CRF, as the thesis most likely ran it: "All of the
  # experiments are implemented in a MATLAB environment" (section 3.5), and MATLAB's
  # squeezesegv2Layers (Lidar Toolbox) documents a layer graph ending in a focal loss layer, with
  # options for encoder and context aggregation modules and no CRF layer or option. The thesis's
  # own account (section 3.3) gives the CRF to SqueezeSeg and lists SqueezeSegV2's changes
  # (CAM, focal loss, mask, batch norm) without one. The original code (xuanyuzhou98/SqueezeSegV2)
  # always applies the CRF: squeezesegv2_crf, a seventh column beside the thesis's six.
  networks:
    unet: {}
    segnet: {}
    segunet3d: {}
    squeezesegv2: {crf: false}
    squeezesegv2_crf: {network: squeezesegv2, crf: true, label: "SqueezeSegV2 + CRF"}
    pointseg: {}
    salsanext: {}
  training: {epochs: 20, optimizer: sgd, lr: 0.001, momentum: 0.9}
  batch_size: {512: 16, 1024: 8, 2048: 4}
  class_weights: median_frequency
  experiments:
    # Part 3 (sequence 02) tests, the other five parts train (its registry entry: sources
    # disagree on the split); no val split: the training split holds five sequences, so whole
    # sequences pick the best epoch (pcss.range.validation: the last one, 05, about a fifth of
    # the 2,988 scans' training part: no sequence is smaller than a tenth).
    # A 40-line sensor in 64-row images, as the thesis did: at least 24 of the 64 rows stay empty.
    semanticposs:
      train: [train]
      test: test
      default: {width: 1024, segment: 50, bands: features}
      sweep: {width: [512, 1024, 2048], segment: [30, 50, 70], bands: [xyz, features]}
    # The official pt_train / pt_val / pt_test lists. The Ouster's own 64 x 2048 grid gives the
    # pixels (ring, column; "each sequence is initially organized in 64 x N", section 3.5):
    # projected by angle, its measured -16.4..+17.0 degrees would fill only about 48 of 64 rows of the
    # +-22.5 degree field of view.
    rellis3d:
      train: [train]
      val: val
      test: test
      pixel_grid: sensor
      default: {width: 512, segment: 50, bands: features}
      sweep: {width: [512, 1024, 2048], segment: [30, 50, 70], bands: [xyz, features]}

# Chapter 4, second half (pcss.points; schema pcss/data/schemas/points.schema.yaml): RandLA-Net
# trained once per subset (section 4.5: "model training per subset") on the ranking stage's
# tables above, as the thesis ran it through Open3D-ML: its Toronto-3D configuration (65,536
# points per sample, k 16, ratios 4 4 4 4 2, widths 16-512, 0.05 m grid), 200 epochs of 50
# iterations at batch 2, Adam at 0.001 with decay 0.99 per epoch, weights 1 / (f + 0.02).
# Tables 4.1 / 4.3 / 4.5 and Figures 4.5 / 4.7 / 4.9 go to results/report/chapter4/<dataset>/,
# beside Superpoint Graph's published Tables 4.2 / 4.4 / 4.6. Jobs ask SLURM for a GPU.
# The best epoch (by mIoU): SZTAKI-CityMLS's own val split; Toronto-3D and Paris-CARLA-3D have
# none (Open3D-ML's config validates Toronto-3D on its test tile L002: not here), so the far
# tenth of the training split along its main axis, 5 m from any training point, validates.
# Each patch is centred and scaled as Open3D-ML's Toronto-3D configuration does
# (pcss.points.data.patch_coordinates).
# Superpoint Graph on the same subsets (Tables 4.2 / 4.4 / 4.6, Figures 4.6 / 4.8 / 4.10): the
# thesis's training (500 epochs of 1 iteration, learning rate 0.01, batch 2) with the reference's
# lr steps and clipping, and its outdoor (Semantic3D) partition: 0.05 m voxels, reg_strength 0.8
# (networks/spg defaults, pcss/data/schemas/points.schema.yaml). Each split is partitioned once,
# tile by tile, for every subset.
points:
  threads: 4
  networks: {randlanet: {}, spg: {}}
  experiments:
    toronto3d: {train: [train], test: test, subsets: [T1, T2, T3, T4, T5, T6, T7, T8, T9, T10]}
    sztaki_citymls: {train: [train], val: val, test: test, subsets: [S1, S2, S3, S4, S5]}
    paris_carla3d: {train: [train], test: test, subsets: [P1, P2, P3, P4, P5, P6, P7, P8, P9, P10]}
