# A real-data check of Chapter 4's RandLA-Net against the Chapter 2 classifiers on one split: the
# Oakland part3_an sample (the team's shared sample, or `snakemake samples`), trained north of
# y = 140 m, tested south of y = 130 m (a 10 m gap; datasets/oakland_gap.yaml beside this file).
#
#   PCSS_SHARED_DATA=../shared/data .venv/bin/snakemake --configfile config/oakland_ch4/config.yaml --cores 2
#
# from the checkout (the paths below are relative to the working directory; results/ there).
#
# RandLA-Net on three subsets (O1 = xyz, O2 = xyz + every geometric feature at k100-d0.5, O4 =
# xyz + the Chi2 selection), 16,384 points per sample, widths 16-256, 30 epochs of 10 steps; the
# eight classifiers on the 1 and 1.5 m spheres; Superpoint Graph on the same three subsets, each
# split partitioned once. Metrics on every labelled test point of each.
dataset_dirs: [config/oakland_ch4/datasets]
datasets:
  oakland_gap: {}
features:
  oakland_gap: [k100-d0.5, r1-1.5]
ranking:
  threads: 2
  datasets:
    oakland_gap: {subsets: config/oakland_ch4/subsets/oakland_gap.yaml, score_on: [train], materialise: [train, test]}
classic:
  classifiers: {lda: {}, rf: {n_estimators: 50}, gnb: {}, lr: {}, mlp: {max_iter: 50}, dt: {}, svm: {}, knn: {}}
  experiments:
    oakland_gap: {train: train, test: [test], neighbourhood: r1-1.5, sample: 20000}
points:
  threads: 1
  networks:
    randlanet: {dims: [16, 32, 64, 128, 256], bn_momentum: 0.1}
    # Superpoint Graph: reg_strength 0.03 (the reference's S3DIS value), chosen on the training
    # split's partition alone: at the outdoor 0.8 its 39,784 points make 78 superpoints (oracle
    # OA 0.972), too few to train on once the validation region is cut off; 0.1 makes 312
    # (0.978), 0.03 1,088 (0.992), counted before the cut pursuit's retries in pieces. 100 epochs of one step of two graphs (the thesis: 500).
    spg: {partition: {reg_strength: 0.03}, training: {epochs: 100}}
  sampling: {num_points: 16384, grid: 0.05}
  training: {epochs: 30, steps_per_epoch: 10, optimizer: adam, lr: 0.005, lr_decay: 0.95}
  experiments:
    oakland_gap: {train: [train], test: test, subsets: [O1, O2, O4]}
