# Toronto-3D feature ranking and subsets: thesis sections 4.4.6 and 4.5.1, Figure 4.2.
dataset: toronto3d
description: >-
  Nine geometric features on the 100 nearest points within 0.5 m, scored by IG, Chi² and
  ReliefF (RF importance alongside, for Chapter 2); the thesis kept 4 by IG, 3 by Chi² and
  4 by ReliefF and built T1..T10 from them.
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

# The thesis's counts (section 4.5.1); its breakpoints were chosen by eye on Figure 4.2.
selection:
  ig: {mode: top_k, k: 4}
  chi2: {mode: top_k, k: 3}
  relieff: {mode: top_k, k: 4}

subsets:
  T1: [xyz]                    # only 3D coordinates
  T2: [xyz, rgb]               # 3D coordinates and RGB
  T3: [xyz, geometric]         # 3D coordinates and all geometric features
  T4: [xyz, ig]                # 3D coordinates and 4 selected features with IG
  T5: [xyz, chi2]              # 3D coordinates and 3 selected features with Chi2
  T6: [xyz, relieff]           # 3D coordinates and 4 selected features with ReliefF
  T7: [xyz, rgb, geometric]    # 3D coordinates, RGB and all geometric features
  T8: [xyz, rgb, ig]           # 3D coordinates, RGB and 4 selected features with IG
  T9: [xyz, rgb, chi2]         # 3D coordinates, RGB and 3 selected features with Chi2
  T10: [xyz, rgb, relieff]     # 3D coordinates, RGB and 4 selected features with ReliefF

# What the text says was selected (Figure 4.2 itself is an image): reported, not enforced.
thesis:
  ig:
    count: 4
    includes: [height_difference]
    excludes: [linearity]
    note: "height difference highest in all three methods; linearity out (4.5.1); T4 and T6 differ by one feature (4.6)"
  chi2:
    count: 3
    includes: [height_difference]
    excludes: [linearity, omnivariance]
    note: "T6 adds only omnivariance to T5 (4.6)"
  relieff:
    count: 4
    includes: [height_difference, omnivariance]
    excludes: [linearity]
    note: "Chi2's three plus omnivariance (4.6); all but height difference very low and close together"
