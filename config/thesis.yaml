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
