# The embedded demo: runs end to end on synthetic scenes and the real samples in ../shared/data
# (PCSS_SHARED_DATA), with no download and no network.
seed: 42
datasets_root: resources/datasets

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

# Chapter 4's feature ranking, selection and subsets (schema workflow/schemas/ranking.schema.yaml):
# scored on the training split's core points, subset tables written for every split.
ranking:
  threads: 2
  datasets:
    synthetic_mls: {subsets: synthetic_mls, score_on: [train], materialise: [train, test]}
    oakland_sample: {subsets: oakland_sample, score_on: [train], materialise: [train, test]}
