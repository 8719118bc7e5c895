# SZTAKI-CityMLS (thesis Chapter 4). DATASETS.md section 7 found almost nothing; the facts
# below are the thesis's (4.4.1.2 and Tables 4.3-4.4).
name: sztaki_citymls
description: >-
  SZTAKI-CityMLS (MTA SZTAKI, Budapest): about 327 M annotated MLS points of urban scenes
  (roads, squares, parks, trams and buses, pedestrians, vegetation), coordinates only.
kind: mls
sensor: Riegl VMX-450
source:
  page: unknown
  urls: []
  registration: unknown
  licence: unknown
  citation: "SZTAKI-CityMLS (thesis ref. [14]); related: Nagy and Benedek, 3D CNN based phantom object removing from mobile laser scanning data"
  archives:
    - name: sztaki_citymls_text.zip
      url: unknown
      sha256: unknown
      size: unknown
      note: >-
        a name of our choosing: a zip of the parts as text files in the layout of splits
        (train/, val/, test/); nothing about the real distribution is known
  instructions: >-
    No source is known (ask MTA SZTAKI's Machine Perception Research Laboratory). Write each of
    the six parts as a whitespace-separated text file (columns as in read/columns: x y z label;
    edit read/columns, classes and class_maps/thesis9/map to your files) and put four in
    raw/train/, one in raw/val/ and one in raw/test/, named *.txt.
  notes: >-
    No dataset page, loader or README was found (DATASETS.md). The "phantom" class: long,
    sparse, irregular segments caused by objects moving together with the MLS platform (SZTAKI
    paper [3P]). Thesis: no official division; of its 6 parts, 4 were used for training, 1 for
    validation and 1 for testing (which ones is not said); only 3D coordinates (no RGB, so no
    colour subsets: S1..S5). Evaluated classes (Tables 4.3-4.4): phantom, tram/bus,
    pedestrian, car, vegetation, column, street furniture, ground, facade. The sensor and the
    327 M figure are the thesis's, not confirmed elsewhere.
location: "${PCSS_DATASETS_ROOT}/sztaki_citymls/raw"
# The format is unknown: the parts are read as whitespace-separated text with the column spec
# below (the configurable text reader, pcss.io.ascii.read_text). Edit columns (names from
# pcss.io.canonical; "skip" drops a column), delimiter and skip_rows to match your files.
format: text
read:
  columns: [x, y, z, label]
unit: unknown
to_metres: 1.0          # placeholder: the unit is not known
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
classes: {}             # label ids not found: fill in with your files' ids
class_maps:
  thesis9:
    description: >-
      the nine classes of the thesis's Tables 4.3-4.4, in table order; the map is empty
      because the native ids are unknown (every point is ignored until it is filled in)
    names: [phantom, tram_bus, pedestrian, car, vegetation, column, street_furniture, ground, facade]
    ignore: -1
    map: {}
default_class_map: thesis9
# Thesis: 4 parts train / 1 validation / 1 test of 6, which ones unknown: sort them into folders.
splits:
  train: [{files: ["train/*.txt"], note: "which 4 of the 6 parts the thesis trained on is unknown"}]
  val: [{files: ["val/*.txt"], note: "which part is unknown"}]
  test: [{files: ["test/*.txt"], note: "which part is unknown"}]
unknowns:
  - "dataset page, download address, registration and licence"
  - "file format, per-point fields and dtypes (read/columns is a placeholder for the text reader)"
  - "label ids (classes) and therefore the class map"
  - "names of the 6 parts and which 4 / 1 / 1 the thesis used for training / validation / testing"
  - "coordinate unit and CRS"
