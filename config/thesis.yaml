# The thesis's reproduction: the eight datasets of the thesis, every split of each. Later issues
# add the experiment grid (features, rankings, models). Run with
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
  toronto3d: [k100-d0.5]
  sztaki_citymls: [k100-d0.5]
  paris_carla3d: [k100-d0.5]

# Chapter 4's feature ranking (IG, Chi², ReliefF, RF importance), selection and subsets
# T1..T10, S1..S5, P1..P10 (config/subsets/<dataset>.yaml; schema workflow/schemas/ranking.schema.yaml).
# Scored on every core point of the training split; subset tables for every split.
ranking:
  threads: 8
  datasets:
    toronto3d: {subsets: toronto3d, score_on: [train], materialise: [train, test]}
    sztaki_citymls: {subsets: sztaki_citymls, score_on: [train], materialise: [train, val, test]}
    paris_carla3d: {subsets: paris_carla3d, score_on: [train], materialise: [train, test]}
