# Your own labelled point clouds through Chapter 2: features, the eight classifiers, the report.
#
#   MY_SURVEY=/path/to/my_survey .venv/bin/snakemake --configfile config/own_data/config.yaml --cores all
#
# The dataset entry is datasets/my_survey.yaml beside this file (found through dataset_dirs,
# before the built-in entries); docs/own-data.md walks through each key. Results land in
# results/: models in results/models/my_survey/, metrics in results/metrics/my_survey/, the
# tables and figures in results/report/chapter2/ (oa_/f1_/prf_/topdown_my_survey_test.*: no
# thesis table matches an own dataset, so they carry this run's values only).
dataset_dirs: [config/own_data/datasets]

datasets:
  my_survey: {}

# Spheres of 1 and 2 m around every point, from one neighbour search (add radii to taste:
# r0.5-1-1.5-2-3 is the thesis's; a radius needs tiling.buffer >= it in the dataset entry).
features:
  my_survey: [r1-2]

classic:
  classifiers:
    lda: {}
    rf: {n_estimators: 50}
    gnb: {}
    lr: {}
    mlp: {max_iter: 100}
    dt: {}
    svm: {}
    knn: {}
  experiments:
    my_survey:
      train: train
      test: [test]
      neighbourhood: r1-2
      sample: 20000          # training points per support, drawn at random (seeded)
  importance: {n_repeats: 3, sample_size: 5000}
