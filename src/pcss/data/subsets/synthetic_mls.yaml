# Demo: the synthetic street (Toronto-3D's columns, RGB included), with Toronto's ten subsets.
# Selections use the two automatic modes, so the demo exercises them; the thesis's counts are
# in toronto3d.yaml.
dataset: synthetic_mls
description: Chapter 4's feature space and T1..T10-style subsets on the synthetic MLS street.
neighbourhood: k100-d0.5
label: class
ignore_class: -1

scorers:
  ig: {discretisation: mdl, max_candidates: 256}
  chi2: {discretisation: mdl, max_candidates: 256}
  relieff: {neighbours: 10, samples: 500, seed: 42}
  rf: {trees: 20, sample: 20000, seed: 42}

selection:
  ig: {mode: largest_gap, min_features: 3, max_features: 7}
  chi2: {mode: largest_gap, min_features: 3, max_features: 7}
  relieff: {mode: threshold, fraction: 0.25}
  rf: {mode: top_k, k: 4}

subsets:
  D1: [xyz]
  D2: [xyz, rgb]
  D3: [xyz, geometric]
  D4: [xyz, ig]
  D5: [xyz, chi2]
  D6: [xyz, relieff]
  D7: [xyz, rgb, geometric]
  D8: [xyz, rgb, ig]
  D9: [xyz, rgb, chi2]
  D10: [xyz, rgb, relieff]
  D11: [xyz, rgb, rf]          # RF importance's choice, for comparison with Chapter 2
