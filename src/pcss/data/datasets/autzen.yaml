# Real ALS sample (PDAL test file, 110,000 points). A sample: used where its files are, fetched by `snakemake samples`.
name: autzen
description: >-
  Autzen stadium (Oregon), airborne LiDAR with ASPRS classes; 110,000 points. A real labelled
  sample for tests and the demo, not a thesis dataset.
kind: als
sensor: unknown
source:
  page: unknown
  urls: []
  registration: false
  licence: "PDAL's LICENSE.txt covers its distribution (PDAL test data)"
  citation: "PDAL/PDAL @ 848185218625dfe3a6be6e158a5c99b9d8a497fd, test/data/las/autzen_class.las"
  notes: >-
    LAS 1.2, point format 3 (RGB, intensity, returns, GPS time), scale 0.01, offset 0.
    The sample README gives the unit as US survey feet (x 0.3048006 for metres), but the file
    itself says international foot: GeoKey ProjLinearUnits (3076) = 9002, the WKT VLR has
    UNIT["foot",0.3048], and its false easting 1312335.958 ft is exactly 400000 m / 0.3048
    (EPSG:2994, Oregon GIC Lambert (ft)). We follow the file; the two differ by 2 ppm
    (2 mm over this 360 m extent).
location: "${PCSS_SHARED_DATA}"
sample:
  licence: "PDAL's test data, distributed under PDAL's LICENSE.txt; fetched from PDAL's repository, not copied into pcss"
  files:
    - path: als/autzen_class.las
      url: "https://raw.githubusercontent.com/PDAL/PDAL/848185218625dfe3a6be6e158a5c99b9d8a497fd/test/data/las/autzen_class.las"
      sha256: d677a38cd6e784438e0a13c3fbc89fe106e08888b74244f561ff0bd9be32ddc9
format: las
read: {}
unit: foot
to_metres: 0.3048
offset: [0, 0, 0]
crs: >-
  NAD83(HARN) Lambert Conformal Conic (standard parallels 43 and 45.5, origin 41.75 N 120.5 W,
  false easting 1312335.958 ft), from the file's WKT VLR
tiling: {mode: grid, size: 50, buffer: 3}
classes:                     # ASPRS codes present in the file (sample README counts)
  1: unclassified            # 3,499
  2: ground                  # 3,147
  5: high_vegetation         # 36,768
  6: building                # 66,586
class_maps:
  three_class:
    description: the thesis's Chapter 2 reduction (building / vegetation / ground); 1 ignored
    names: [building, vegetation, ground]
    ignore: -1
    map: {6: 0, 5: 1, 2: 2}
default_class_map: three_class
# Spatial split at x = 636700 ft (native units; extent x 636001.76..637179.22,
# y 848935.20..849497.90). Measured with laspy on autzen_class.las:
#   train  x <  636700: 71,954 points (1: 1,954, 2 ground: 1,622, 5 veg: 19,323, 6 building: 49,055)
#   test   x >= 636700: 38,046 points (1: 1,545, 2 ground: 1,525, 5 veg: 17,445, 6 building: 17,531)
# Ground is the scarce class (3,147 in all); this cut halves it and keeps about 2:1 points.
splits:
  train: [{files: ["als/autzen_class.las"], region: {xmax: 636700}}]
  test: [{files: ["als/autzen_class.las"], region: {xmin: 636700}}]
unknowns:
  - "sensor"
  - "acquisition date and point density"
