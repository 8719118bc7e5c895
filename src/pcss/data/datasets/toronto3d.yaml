# Toronto-3D (thesis Chapter 4). Facts: DATASETS.md section 6 (README and Open3D-ML), thesis 4.4.1.1.
name: toronto3d
description: >-
  Toronto-3D urban MLS: about 1 km of road (4 tiles L001-L004 of about 250 m), about 78.3 M
  points with XYZ, RGB, intensity, GPS time, scan angle rank and label; 8 classes + unclassified.
kind: mls
sensor: Teledyne Optech Maverick MLS
source:
  page: "https://github.com/WeikaiTan/Toronto-3D"
  urls:
    - "https://1drv.ms/u/s!Amlc6yZnF87psX6hKS8VOQllVvj4?e=yWhrYX"
    - "https://pan.baidu.com/s/16FVZqPU-I56rFRrGWoaxXA"
  registration: false
  licence: CC BY-NC 4.0
  citation: "Toronto-3D, WeikaiTan/Toronto-3D README (thesis ref. [108])"
  archives:
    - name: Toronto_3D.zip
      url: unknown            # the direct link of Open3D-ML's script is not recorded; the share pages are in urls
      sha256: unknown
      size: unknown
      anchors: ["L00?.ply"]   # L001.ply..L004.ply land in raw/ whether or not the zip has a top folder
      note: "name from Open3D-ML's download script; whether it holds a top folder is unknown"
  instructions: >-
    No registration, but no direct address: open the OneDrive share
    https://1drv.ms/u/s!Amlc6yZnF87psX6hKS8VOQllVvj4?e=yWhrYX (or Baidu
    https://pan.baidu.com/s/16FVZqPU-I56rFRrGWoaxXA, extraction code aewp) in a browser and
    download Toronto_3D.zip; or put L001.ply..L004.ply in raw/.
  notes: >-
    Baidu extraction code aewp. Open3D-ML's download script unzips Toronto_3D.zip; one third
    party got 301 then 403 from OneDrive [3P]. Binary PLY (CloudCompare export): x, y, z
    float64; red, green, blue uint8; scalar_Intensity, scalar_GPSTime, scalar_ScanAngleRank,
    scalar_Label float32 (the label is a float) [3P]. UTM offset (627285, 4841948, 0) to be
    subtracted (README; Open3D-ML hard-codes it): confirmed. Split train L001, L003, L004 /
    test L002 (thesis, Open3D-ML; the README states none); Open3D-ML also validates on L002.
    Label 1 is "Road" in the README, "Ground" in Open3D-ML. Open3D-ML has two different
    class-count vectors (probably label versions; README 2020-04-23 "Fixed some labelling
    errors. Major revision on cars"). Known issues (README): RGB misassigned on tall vehicles,
    RGB artefacts and points from moving vehicles. Density about 1000 pts/m2 (thesis).
location: "${PCSS_DATASETS_ROOT}/toronto3d/raw"
format: ply
read:
  fields:
    x: x
    y: y
    z: z
    red: red
    green: green
    blue: blue
    intensity: scalar_Intensity
    gps_time: scalar_GPSTime
    scan_angle: scalar_ScanAngleRank
    label: scalar_Label
unit: m
to_metres: 1.0
offset: [627285, 4841948, 0]
crs: unknown                 # UTM per the README; zone not stated in the sources read
tiling: {mode: grid, size: 50, buffer: 3}
classes:                     # README ids
  0: unclassified
  1: road
  2: road_marking
  3: natural
  4: building
  5: utility_line
  6: pole
  7: car
  8: fence
class_maps:
  eight_class:
    description: the 8 evaluated classes (thesis Table 4.1 order); 0 unclassified ignored
    names: [road, road_marking, natural, building, utility_line, pole, car, fence]
    ignore: -1
    map: {1: 0, 2: 1, 3: 2, 4: 3, 5: 4, 6: 5, 7: 6, 8: 7}
default_class_map: eight_class
splits:
  train:
    - {files: ["L001.ply"]}
    - {files: ["L003.ply"]}
    - {files: ["L004.ply"]}
  test: [{files: ["L002.ply"]}]
unknowns:
  - "archive size and layout (whether Toronto_3D.zip extracts into a subfolder)"
  - "per-tile point counts"
  - "UTM zone / CRS name"
  - "which label version the thesis used"
