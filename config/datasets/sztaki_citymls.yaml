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
  notes: >-
    No dataset page, loader or README was found (DATASETS.md). The "phantom" class: long,
    sparse, irregular segments caused by objects moving together with the MLS platform (SZTAKI
    paper [3P]). Thesis: no official division; of its 6 parts, 4 were used for training, 1 for
    validation and 1 for testing (which ones is not said); only 3D coordinates (no RGB, so no
    colour subsets: S1..S5). Evaluated classes (Tables 4.3-4.4): phantom, tram/bus,
    pedestrian, car, vegetation, column, street furniture, ground, facade. The sensor and the
    327 M figure are the thesis's, not confirmed elsewhere.
location: "${PCSS_DATASETS_ROOT}/sztaki_citymls/raw"
format: unknown
read: {}
unit: unknown
to_metres: 1.0          # placeholder: the unit is not known
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
classes: {}             # label ids not found
class_maps:
  thesis9:
    description: >-
      the nine classes of the thesis's Tables 4.3-4.4, in table order; the map is empty
      because the native ids are unknown
    names: [phantom, tram_bus, pedestrian, car, vegetation, column, street_furniture, ground, facade]
    ignore: -1
    map: {}
default_class_map: thesis9
splits: {}              # thesis: 4 parts train / 1 validation / 1 test of 6, which ones unknown
unknowns:
  - "dataset page, download address, registration and licence"
  - "file format, per-point fields and dtypes"
  - "label ids (classes) and therefore the class map"
  - "names of the 6 parts and which 4 / 1 / 1 the thesis used for training / validation / testing"
  - "coordinate unit and CRS"
