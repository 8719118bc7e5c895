# Real scan sample: one RELLIS-3D Ouster frame. A sample: used where its files are, fetched by `snakemake samples`.
name: rellis3d_sample
description: >-
  One RELLIS-3D frame (000104, Ouster OS1-64, 131,072 points = 64 x 2048, 53,364 zero
  returns) in SemanticKITTI layout, for tests and the range-image demo.
kind: scans
sensor: Ouster OS1 64-channel
source:
  page: unknown
  urls: []
  registration: false
  licence: CC BY-NC-SA 3.0
  citation: "unmannedlab/RELLIS-3D @ c17a118fcaed1559f03cc32cc3a91dedc557f8b8, utils/example/000104.{bin,label}"
  notes: >-
    The .label sits next to the .bin (not in a labels/ folder). Intensity is the PLY intensity
    / 65535 [M]. The grid order was disputed (DATASETS.md [M]: the ring index cycles fastest; the
    sample README: row-major by ring). Measured here on this frame: column-major, point i is
    ring i % 64, column i // 64 (each ring's elevation spreads < 1e-6 deg; grouped row-major a
    "ring" spreads ~6 deg); see pcss.io.kitti and tests/io. Range-image fov +-22.5 deg as
    rellis3d (whose notes say what it does to the rows of this frame).
location: "${PCSS_SHARED_DATA}"
sample:
  licence: "CC BY-NC-SA 3.0 (non-commercial): fetched from its source, never redistributed by pcss"
  files:
    - path: scans/rellis3d/000104.bin
      url: "https://raw.githubusercontent.com/unmannedlab/RELLIS-3D/c17a118fcaed1559f03cc32cc3a91dedc557f8b8/utils/example/000104.bin"
      sha256: ed81a9c3636d55b17d78058c72545d5d22419beecf174d50596d23ae178752af
    - path: scans/rellis3d/000104.label
      url: "https://raw.githubusercontent.com/unmannedlab/RELLIS-3D/c17a118fcaed1559f03cc32cc3a91dedc557f8b8/utils/example/000104.label"
      sha256: 9b8c65b710873e931af4ac6dfc7d3dd2298696514ab721e50300bd55ad5b634e
format: kitti
read:
  grid: {rings: 64, columns: 2048, order: column_major}
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: sensor frame
tiling: {mode: frames}
# Range-image field of view: as rellis3d (SalsaNext's Ouster config); see rellis3d's notes.
projection: {fov_up: 22.5, fov_down: -22.5}
classes:                     # RELLIS-3D ontology (benchmarks/SalsaNext/.../labels/rellis.yaml)
  0: void                    # 68,284 in this frame
  1: dirt
  3: grass                   # 18,040
  4: tree                    # 17,872
  5: pole
  6: water
  7: sky
  8: vehicle
  9: object
  10: asphalt
  12: building
  15: log
  17: person                 # 1,310
  18: fence                  # 595
  19: bush                   # 3,360
  23: concrete               # 20,242
  27: barrier
  31: puddle                 # 1,269
  33: mud                    # 100
  34: rubble
class_maps:
  learning14:
    description: >-
      the RELLIS-3D/SalsaNext learning_map (14 classes; void, dirt, sky, object, asphalt and
      building -> ignore), as in rellis3d.yaml
    names: [grass, tree, pole, water, vehicle, log, person, fence, bush, concrete, barrier, puddle, mud, rubble]
    ignore: -1
    map: {3: 0, 4: 1, 5: 2, 6: 3, 8: 4, 15: 5, 17: 6, 18: 7, 19: 8, 23: 9, 27: 10, 31: 11, 33: 12, 34: 13}
default_class_map: learning14
# One frame only: train and test are the same frame, for smoke tests (scores on it mean nothing).
splits:
  train: [{files: ["scans/rellis3d/*.bin"]}]
  test: [{files: ["scans/rellis3d/*.bin"]}]
unknowns: []
