# An own dataset: a folder of labelled LAS/LAZ files with ASPRS classification codes, split by
# sub-folder. Copy this file, rename it (the file name is the dataset's name) and edit the keys.
name: my_survey
description: >-
  Labelled airborne LiDAR tiles of one survey: train/*.las trains, test/*.las tests.
kind: als                    # als: airborne; mls: mobile; scans: spinning-LiDAR frames
sensor: unknown
source:                      # where it came from (for your records; nothing is downloaded)
  page: unknown
  urls: []
  registration: false
  licence: "yours"
  citation: "yours"
# Where the files are: $MY_SURVEY if set, else data/my_survey in the working directory.
location: "${MY_SURVEY:-data/my_survey}"
format: las                  # las (.las/.laz), ply, text, ... (pcss.io.FORMATS)
read: {}                     # PLY / text: which field is x, y, z, the label (see docs/own-data.md)
unit: m                      # coordinates in metres; feet: unit: foot, to_metres: 0.3048
to_metres: 1.0
offset: [0, 0, 0]            # subtracted on reading; 0 keeps the file's own (float64 is exact)
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}   # buffer >= the largest feature radius
classes:                     # the codes in the files' classification field
  1: unclassified
  2: ground
  3: low_vegetation
  4: medium_vegetation
  5: high_vegetation
  6: building
class_maps:
  # what the classifiers learn: Chapter 2's three classes; codes not listed (1 here) are kept
  # as ignored points: neither trained on nor scored
  three_class:
    names: [building, vegetation, ground]
    ignore: -1
    map: {6: 0, 4: 1, 5: 1, 2: 2, 3: 2}
default_class_map: three_class
splits:                      # glob patterns under location; each must match at least one file
  train: [{files: ["train/*.la[sz]"]}]
  test: [{files: ["test/*.la[sz]"]}]
unknowns: []
