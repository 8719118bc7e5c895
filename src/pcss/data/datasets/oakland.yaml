# CMU Oakland 3-D (thesis Chapter 2). Facts: the dataset's page and publication, thesis 2.4.1,
# and the header of the real sample mls/oakland_part3_an.xyz_label_conf (oakland_sample.yaml).
name: oakland
description: >-
  CMU Oakland 3-D MLS point clouds (cvpr09 release): training, validation and testing parts,
  reduced by the thesis to building (facade) / vegetation / ground.
kind: mls
sensor: SICK laser on a vehicle
source:
  page: "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/doc/"
  urls:
    - "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/training.zip"
    - "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/validation.zip"
    - "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/testing.zip"
  registration: false
  licence: unknown
  citation: "CMU Oakland 3-D point cloud dataset, cvpr09 release (thesis ref. [56])"
  # Each zip lands in its split's folder whatever its member paths are (the anchor keeps the
  # file name only): training\ and validation\ members are known [3P], testing's are not.
  archives:
    - name: training.zip
      url: "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/training.zip"
      sha256: unknown
      size: unknown
      extract_to: training
      anchors: ["*.xyz_label_conf"]
    - name: validation.zip
      url: "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/validation.zip"
      sha256: unknown
      size: unknown
      extract_to: validation
      anchors: ["*.xyz_label_conf"]
    - name: testing.zip
      url: "http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/testing.zip"
      sha256: unknown
      size: unknown
      extract_to: testing
      anchors: ["*.xyz_label_conf"]
      note: "member names of this zip are not known; the anchor puts every .xyz_label_conf in testing/"
  instructions: >-
    No registration: the workflow downloads the three zips. By hand: fetch training.zip,
    validation.zip and testing.zip from http://www.cs.cmu.edu/~vmr/datasets/oakland_3d/cvpr09/data/
    into downloads/, or unzip them so that raw/training/, raw/validation/ and raw/testing/ hold
    the *.xyz_label_conf files (the zips use Windows backslashes; 'unzip' and pcss handle them).
  notes: >-
    ASCII *.xyz_label_conf, one point per line "x y z label confidence", '#' comment lines
    first (57 of them in part3_an: the ontology). Zip member names use Windows backslashes
    (training\oakland_part3_an_training.xyz_label_conf); Python zipfile extraction failed for
    one loader, which shelled out to unzip [3P]. Members: training part3_an, validation
    part3_am, testing the other part2_a* / part3_a* files [3P]. A class mapping exists at
    .../cvpr09/doc/filtering_mapping.txt but its contents were not seen, so the 5-class
    grouping of the full ontology below is reasoned, not copied (see the class map comment).
    Thesis: 36,932 training, 91,579 validation and 1.3 M testing points, 5 classes (ground,
    vegetation, facade, wire, pole/trunk); three-class totals (Table 2.1) training 33,275
    (building 4,713, vegetation 14,441, ground 14,121), test 1,312,583 (111,112 / 267,328 /
    934,146). About 1.6 M points in total [3P]. The derived *_rf.node_features course files
    (3 header lines, x y z node_id label f1..f9 bias) are a different variant. Unit: metres
    per the sample README (the thesis's support radii of 0.5-3 m on it agree).
location: "${PCSS_DATASETS_ROOT}/oakland/raw"
format: oakland
read: {}
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
# Names from the header of oakland_part3_an.xyz_label_conf (the dataset's own list); ids marked
# [3P] only appear in the third-party transcription quoted in DATASETS.md (idx:2305765334) or in
# the sample README; 9999 occurs in part3_an (210 points) but in no list.
classes:
  0: camera                      # [3P]
  1000: to_label
  1001: undet
  1002: linear_misc
  1003: surf_misc
  1004: scatter_misc             # the 5-class "veg" code
  1005: artifact
  1100: default_wire             # the 5-class "wire" code
  1101: wire_bundle
  1102: isolated_wire
  1103: utility_pole             # the 5-class "pole/trunk" code
  1104: crossarm
  1105: support_wire
  1106: support_pole
  1107: lamp_support
  1108: transformer
  1109: fire_hydrant
  1110: post
  1111: sign
  1112: pylon
  1113: bench
  1114: lamp_obj
  1115: traffic_lights_obj
  1116: traffic_lights_support
  1117: garbage                  # [3P]
  1118: crosswalk_light          # [3P]
  1119: parking_meter            # [3P]
  1200: load_bearing             # the 5-class "ground" code
  1201: cliff
  1202: ground
  1203: paved_road
  1204: trail
  1205: curb
  1206: walkway
  1207: guardrail
  1300: foliage
  1301: grass
  1302: small_trunk
  1303: large_trunk
  1304: thin_branch
  1305: thick_branch
  1306: shrub
  1400: facade                   # the 5-class "facade" code
  1401: wall
  1402: stairs
  1403: door
  1404: window
  1405: chimney
  1406: roof
  1407: chainlinkfence
  1408: fence_obj
  1409: gate
  1410: ceiling
  1411: facade_ledge             # [3P] and sample README
  1412: column                   # [3P] and sample README
  1413: mailbox                  # [3P] and sample README
  1500: human
  1501: vehicle
  1600: rock
  1601: concertina_wire
  9999: unlisted_9999
class_maps:
  # Thesis 2.4.1: 5 classes (ground, vegetation, facade, wire, pole/trunk); wire and pole/trunk
  # removed (few points); facade renamed building. The files may hold the 5 codes only
  # (1004 / 1100 / 1103 / 1200 / 1400) or the full ontology (part3_an holds the full one); this
  # map covers both. How the full ids fall into the 5 classes:
  # - building = facade family. Evidence: on part3_an, facade 1400 (3,074) + wall 1401 (1,639)
  #   = 4,713, exactly the thesis's training "Building (Facade)" count, so stairs 1402 (51) and
  #   gate 1409 (129) are NOT building. Building surfaces absent from part3_an (door, window,
  #   chimney, roof, ceiling, facade_ledge, column) are mapped to building as parts of the
  #   facade. Fences (1407, 1408) are ignored like the gate and like Vaihingen's fence/hedge.
  # - vegetation = 1004 scatter_misc (the 5-class veg code) + foliage, branches, shrub.
  # - trunks (1302, 1303): the 5-class name is "pole/trunk", so trunks go with poles -> removed.
  # - wire (1100, 1101, 1102, 1105 support_wire, 1601 concertina_wire) -> removed.
  # - pole (1103, 1104 crossarm, 1106, 1107, 1110 post, 1111 sign, 1112 pylon, 1114 lamp,
  #   1115/1116 traffic lights, 1118) -> removed.
  # - ground = 1200 load_bearing (the 5-class ground code) + cliff, ground, paved_road, trail,
  #   curb, walkway. Grass (1301) -> ground: ambiguous (the ontology files it under 13xx
  #   vegetation), but it is a load-bearing surface, the thesis's Vaihingen ground includes low
  #   vegetation, and DublinCity's L2 ground includes grass. part3_an has no grass, so no count
  #   settles it. Guardrail (1207) is a barrier, not a surface -> ignored.
  # - everything else (misc, objects, human, vehicle, rock, stairs, 9999) -> ignored.
  three_class:
    description: thesis Chapter 2 reduction; wire and pole/trunk removed; see the comment above
    names: [building, vegetation, ground]
    ignore: -1
    map:
      1400: 0
      1401: 0
      1403: 0
      1404: 0
      1405: 0
      1406: 0
      1410: 0
      1411: 0
      1412: 0
      1004: 1
      1300: 1
      1304: 1
      1305: 1
      1306: 1
      1200: 2
      1201: 2
      1202: 2
      1203: 2
      1204: 2
      1205: 2
      1206: 2
      1301: 2
default_class_map: three_class
splits:
  train: [{files: ["training/*.xyz_label_conf"]}]
  val: [{files: ["validation/*.xyz_label_conf"]}]
  test: [{files: ["testing/*.xyz_label_conf"]}]
unknowns:
  - "licence"
  - "CRS"
  - "contents of cvpr09/doc/filtering_mapping.txt (the official full-to-5-class mapping)"
  - "whether the cvpr09 files hold only the 5 reduced codes or the full ontology"
  - "per-split point counts from a source other than the thesis"
  - "exact member names of the testing archive"
  - "meaning of label 9999"
