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
  # Nothing downloadable is known, and the release is CloudCompare BIN, which pcss cannot read:
  # the archive is the CloudCompare export described in docs/datasets.md, of our own making.
  archives:
    - name: dublin_city_ply.zip
      url: unknown
      sha256: unknown
      size: unknown
      note: >-
        a name of our choosing: a zip of the exported PLY files in the layout of splits
        (train/, test_area1/, test_area2/); the release's own archives are unknown
  instructions: >-
    Request the labelled DublinCity set from TCD V-SENSE (https://v-sense.scss.tcd.ie/dublincity/;
    terms not recorded). Its tiles are CloudCompare BIN files: export them with CloudCompare as
    described in docs/datasets.md ("Dublin City: the CloudCompare export") into PLY files with
    a scalar field Label (1 building, 2 ground, 3 vegetation, 0 undefined) and put them in
    raw/train/, raw/test_area1/ and raw/test_area2/.
  notes: >-
    The thesis credits the UCD Urban Modelling Group; UCD (with NYU) made the raw 2015 survey,
    the labels are by TCD V-SENSE. Raw survey: NYU Spatial Data Repository
    https://geo.nyu.edu/catalog/nyu-2451-38684 (41 flight paths, 250-348 pts/m2, flown at
    300 m in March 2015) [3P]; one survey lists the raw data as CC BY 4.0 [3P]; one catalogue
    says "academic use with citation; commercial use requires contact" [3P]. Third-party code
    suggests per-tile CloudCompare BIN files (e.g. T_315500_234500_NE.bin) with class
    sub-entities or folders (building, ground, vegetation), read with cloudComPy; BIN is hard
    to read outside CloudCompare, so it is exported to PLY first (docs/datasets.md); format
    and classes below describe that export. Class hierarchy [3P]: L1 Building, Ground, Vegetation, Undefined; L2
    roof, facade / tree, bush / street, sidewalk, grass; L3 door, window. Thesis: "undefined"
    points removed; training area about 12 M points, 970,000 sampled at random for training
    (building 400,000, vegetation 70,000, ground 500,000); test Area 1 1,580,028 points and
    Area 2 7,002,575 points (Table 2.1), Area 2 covering Area 1.
location: "${PCSS_DATASETS_ROOT}/dublin_city/raw"
# The release is CloudCompare BIN (third-party code); pcss reads the PLY files that the
# CloudCompare export of docs/datasets.md writes: x, y, z (as in the BIN), any scalar fields CC
# keeps (they pass through), and a scalar field "Label" (CloudCompare writes it as scalar_Label).
format: ply
read:
  fields:
    label: scalar_Label
unit: unknown
to_metres: 1.0          # placeholder: the unit is not known (tile names suggest metric eastings)
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
# NOT the release's ids (those are not known): the ids the export step gives each L1 class
# sub-cloud of a tile (docs/datasets.md). L2/L3 classes are not kept apart by the export.
classes:
  0: undefined
  1: building
  2: ground
  3: vegetation
class_maps:
  three_class:
    description: >-
      thesis Chapter 2: the L1 classes building, vegetation, ground; "undefined" ignored (the
      thesis removed it). Ids are the export convention above.
    names: [building, vegetation, ground]
    ignore: -1
    map: {1: 0, 3: 1, 2: 2}
default_class_map: three_class
# The thesis's training area, Area 1 and Area 2 are not given as coordinates or tile names:
# put the exported tiles of each area in its folder.
splits:
  train: [{files: ["train/*.ply"], note: "which tiles form the thesis's training area is unknown"}]
  test_area1: [{files: ["test_area1/*.ply"], note: "which tiles form Area 1 is unknown"}]
  test_area2: [{files: ["test_area2/*.ply"], note: "which tiles form Area 2 (it covers Area 1) is unknown"}]
unknowns:
  - "the release's numeric label ids (classes lists the ids of our export step, not the release's)"
  - "raw file format, per-point fields and dtypes (third-party code suggests CloudCompare BIN); pcss reads the PLY export of docs/datasets.md instead"
  - "archive names, sizes and direct download addresses"
  - "licence and registration terms of the labelled set"
  - "coordinate unit and CRS"
  - "sensor"
  - "which two of the 13 regions the thesis used, and the extents of its training area, Area 1 and Area 2"
  - "the random seed of the thesis's 970,000-point training sample"
