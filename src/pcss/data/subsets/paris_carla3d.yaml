# Paris (real part of Paris-CARLA-3D) feature ranking and subsets: thesis sections 4.4.6 and
# 4.5.1, Figure 4.4.
dataset: paris_carla3d
description: >-
  Nine geometric features on the 100 nearest points within 0.5 m; the thesis kept the same 5
  by IG and by ReliefF, and 3 by Chi², and built P1..P10 from them.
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
  ig: {mode: top_k, k: 5}
  chi2: {mode: top_k, k: 3}
  relieff: {mode: top_k, k: 5}

subsets:
  P1: [xyz]                    # only 3D coordinates
  P2: [xyz, rgb]               # 3D coordinates and RGB
  P3: [xyz, geometric]         # 3D coordinates and all geometric features
  P4: [xyz, ig]                # 3D coordinates and 5 selected features with IG
  P5: [xyz, chi2]              # 3D coordinates and 3 selected features with Chi2
  P6: [xyz, relieff]           # 3D coordinates and 5 selected features with ReliefF
  P7: [xyz, rgb, geometric]    # 3D coordinates, RGB and all geometric features
  P8: [xyz, rgb, ig]           # 3D coordinates, RGB and 5 selected features with IG
  P9: [xyz, rgb, chi2]         # 3D coordinates, RGB and 3 selected features with Chi2
  P10: [xyz, rgb, relieff]     # 3D coordinates, RGB and 5 selected features with ReliefF

thesis:
  ig:
    count: 5
    includes: [height_difference]
  chi2:
    count: 3
    includes: [sphericity, planarity, height_difference]
    note: "sphericity and planarity selected with Chi2 (4.6); height difference selected by all algorithms (4.7)"
  relieff:
    count: 5
    includes: [height_difference]
    same_as: ig
    note: "same 5 features as IG (4.5.1)"
