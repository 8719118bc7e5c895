# SZTAKI-CityMLS feature ranking and subsets: thesis sections 4.4.6 and 4.5.1, Figure 4.3.
# No RGB in this dataset, hence five subsets.
dataset: sztaki_citymls
description: >-
  Nine geometric features on the 100 nearest points within 0.5 m; the thesis kept 7 by IG,
  3 by Chi² and 5 by ReliefF and built S1..S5 from them.
neighbourhood: k100-d0.5
features: [linearity, planarity, sphericity, omnivariance, anisotropy, eigenentropy,
           surface_variation, verticality, height_difference]
label: class
ignore_class: -1

scorers:
  ig: {discretisation: mdl, max_candidates: 1024}
  chi2: {discretisation: mdl, max_candidates: 1024}
  relieff: {neighbours: 10, samples: 2000, seed: 42}
  rf: {trees: 50, sample: 100000, seed: 42}

selection:
  ig: {mode: top_k, k: 7}
  chi2: {mode: top_k, k: 3}
  relieff: {mode: top_k, k: 5}

subsets:
  S1: [xyz]                    # only 3D coordinates
  S2: [xyz, geometric]         # 3D coordinates and all geometric features
  S3: [xyz, ig]                # 3D coordinates and 7 selected features with IG
  S4: [xyz, chi2]              # 3D coordinates and 3 selected features with Chi2
  S5: [xyz, relieff]           # 3D coordinates and 5 selected features with ReliefF

thesis:
  ig:
    count: 7
    includes: [height_difference]
    excludes: [planarity, linearity]
    note: "two features eliminated by IG; planarity and linearity hurt the phantom class, which S3 improves (4.6)"
  chi2:
    count: 3
    includes: [height_difference]
  relieff:
    count: 5
    includes: [height_difference]
