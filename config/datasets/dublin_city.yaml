# DublinCity (thesis Chapter 2). Facts: DATASETS.md section 1 (mostly [3P]) and thesis 2.4.1.
name: dublin_city
description: >-
  DublinCity labelled ALS (Dublin city centre, 2015 survey; more than 260 M of about 1.4 B
  points labelled in 13 hierarchical classes). The thesis used two of its 13 regions (about
  20 M points): one training area and two test areas, reduced to building / vegetation / ground.
kind: als
sensor: unknown
source:
  page: "https://v-sense.scss.tcd.ie/dublincity/"
  urls: []
  registration: unknown
  licence: unknown
  citation: "Zolanvari et al., BMVC 2019, arXiv:1909.03613 (labels, TCD V-SENSE); raw survey Laefer et al. (NYU/UCD 2015)"
  notes: >-
    The thesis credits the UCD Urban Modelling Group; UCD (with NYU) made the raw 2015 survey,
    the labels are by TCD V-SENSE. Raw survey: NYU Spatial Data Repository
    https://geo.nyu.edu/catalog/nyu-2451-38684 (41 flight paths, 250-348 pts/m2, flown at
    300 m in March 2015) [3P]; one survey lists the raw data as CC BY 4.0 [3P]; one catalogue
    says "academic use with citation; commercial use requires contact" [3P]. Third-party code
    suggests per-tile CloudCompare BIN files (e.g. T_315500_234500_NE.bin) with class
    sub-entities or folders (building, ground, vegetation), read with cloudComPy; BIN is hard
    to read outside CloudCompare, so convert (to PLY/LAS/SBF) first: format is "unknown" until
    a converter exists. Class hierarchy [3P]: L1 Building, Ground, Vegetation, Undefined; L2
    roof, facade / tree, bush / street, sidewalk, grass; L3 door, window. Thesis: "undefined"
    points removed; training area about 12 M points, 970,000 sampled at random for training
    (building 400,000, vegetation 70,000, ground 500,000); test Area 1 1,580,028 points and
    Area 2 7,002,575 points (Table 2.1), Area 2 covering Area 1.
location: "${PCSS_DATASETS_ROOT}/dublin_city/raw"
format: unknown
read: {}
unit: unknown
to_metres: 1.0          # placeholder: the unit is not known (tile names suggest metric eastings)
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
classes: {}             # numeric label ids not found (only the class hierarchy, by name)
class_maps:
  three_class:
    description: >-
      thesis Chapter 2: the L1 classes building, vegetation, ground ("undefined" removed). The
      map is empty because the numeric ids are unknown; a converter must assign them.
    names: [building, vegetation, ground]
    ignore: -1
    map: {}
default_class_map: three_class
splits: {}              # no official split; the thesis's training area, Area 1 and Area 2 are not given as coordinates or tile names
unknowns:
  - "numeric label ids (classes) and therefore the class map"
  - "raw file format, per-point fields and dtypes (third-party code suggests CloudCompare BIN)"
  - "archive names, sizes and direct download addresses"
  - "licence and registration terms of the labelled set"
  - "coordinate unit and CRS"
  - "sensor"
  - "which two of the 13 regions the thesis used, and the extents of its training area, Area 1 and Area 2"
  - "the random seed of the thesis's 970,000-point training sample"
