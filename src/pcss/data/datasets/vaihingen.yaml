# ISPRS Vaihingen 3D semantic labelling (thesis Chapter 2). Facts: DATASETS.md section 2, thesis 2.4.1.
name: vaihingen
description: >-
  ISPRS 3D semantic labelling benchmark, Vaihingen (ALS): 9 classes; training and evaluation
  areas, reduced by the thesis to building / vegetation / ground.
kind: als
sensor: unknown
source:
  page: "https://www.isprs.org/resources/datasets/benchmarks/UrbanSemLab/3d-semantic-labeling.aspx"
  urls:
    - "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/Vaihingen3D_Traininig.pts"
    - "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/Vaihingen3D_EVAL_WITH_REF.pts.gz"
  registration: true
  licence: unknown
  citation: "ISPRS 3D Semantic Labeling Contest, Vaihingen; reference labels Niemeyer et al. 2014"
  archives:
    - name: Vaihingen3D_Traininig.pts          # sic: the official spelling; used as is (no extraction)
      url: "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/Vaihingen3D_Traininig.pts"
      sha256: unknown
      size: unknown
    - name: Vaihingen3D_EVAL_WITH_REF.pts.gz   # gunzipped into raw/Vaihingen3D_EVAL_WITH_REF.pts
      url: "ftp://ftp.ipi.uni-hannover.de/ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/Vaihingen3D_EVAL_WITH_REF.pts.gz"
      sha256: unknown
      size: unknown
  instructions: >-
    Registration: request the data with the ISPRS data-request form (linked from the benchmark
    page); the FTP credentials arrive by e-mail. Then fetch Vaihingen3D_Traininig.pts and
    Vaihingen3D_EVAL_WITH_REF.pts.gz from ftp.ipi.uni-hannover.de,
    ISPRS_BENCHMARK_DATASETS/Vaihingen/3DLabeling/ (the address as reported by a third party).
  notes: >-
    Access by the ISPRS data-request form; FTP credentials arrive by e-mail [3P]. "Traininig"
    is misspelt in the official file name. The evaluation file with labels is distributed
    gzipped ([3P] URL). Plain ASCII, whitespace separated, no header; training columns
    X Y Z Intensity return_number number_of_returns label; EVAL_WITH_REF has the label as
    column 7, EVAL_WITHOUT_REF only 6 columns. Label 0 is a real class (powerline). Some
    loaders read the file as xyzrgbl, which is wrong. Coordinates are projected metres with
    large values (README example 497074.93 5419772.04 266.04); the canonical table keeps
    float64, so no offset is set here. Point counts: thesis training 753,859 and test 411,722;
    a third-party README gives 753,876 for an unnamed ISPRS training set. Three-class totals in
    the thesis (Table 2.1): training 736,646 (building 179,295, vegetation 182,778, ground
    374,573), test 399,992 (120,272 / 79,044 / 200,676). No official validation set; one
    loader splits training at y < 5419293.5 for validation [3P].
location: "${PCSS_DATASETS_ROOT}/vaihingen/raw"
format: vaihingen
read: {}                # the vaihingen reader knows the columns (see notes)
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
classes:                # id = label column (ISPRS page and README)
  0: powerline
  1: low_vegetation
  2: impervious_surfaces
  3: car
  4: fence_hedge
  5: roof
  6: facade
  7: shrub
  8: tree
class_maps:
  three_class:
    description: >-
      thesis 2.4.1: roof + facade -> building; tree + shrub -> vegetation; low vegetation +
      impervious surfaces -> ground; powerline, car, fence/hedge removed (few points)
    names: [building, vegetation, ground]
    ignore: -1
    map: {5: 0, 6: 0, 7: 1, 8: 1, 1: 2, 2: 2}
  isprs9:
    description: the nine benchmark classes, in label order (not used by the thesis)
    names: [powerline, low_vegetation, impervious_surfaces, car, fence_hedge, roof, facade, shrub, tree]
    ignore: -1
    map: {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 5, 6: 6, 7: 7, 8: 8}
default_class_map: three_class
splits:
  train: [{files: ["Vaihingen3D_Traininig.pts"]}]
  # ".pts*" takes the file as distributed (.pts.gz) or gunzipped (.pts); keep only one of them.
  test: [{files: ["Vaihingen3D_EVAL_WITH_REF.pts*"]}]
unknowns:
  - "licence and terms of use"
  - "CRS name"
  - "sensor"
  - "evaluation-file point count from a source other than the thesis"
