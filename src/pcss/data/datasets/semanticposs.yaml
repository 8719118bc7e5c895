# SemanticPOSS (thesis Chapter 3). Facts: DATASETS.md section 4, thesis 3.4.1.2.
name: semanticposs
description: >-
  SemanticPOSS (Peking University): Hesai Pandora 40-line LiDAR frames along 1.5 km of campus,
  6 sequences (00-05) in SemanticKITTI layout; 14 classes including unlabeled.
kind: scans
sensor: Hesai Pandora (40-line; one third party says Pandar40P)
source:
  page: "http://www.poss.pku.edu.cn/semanticposs.html"
  urls: []
  registration: false
  licence: CC BY-NC-SA 3.0
  citation: "SemanticPOSS, PKU POSS lab (thesis ref. [93])"
  archives:
    - name: SemanticPOSS_dataset.zip
      url: unknown            # the path .../OpenDataResource/SemanticPOSS/SemanticPOSS_dataset.zip is known, its host is not recorded
      sha256: unknown
      size: 2410727418
      anchors: ["sequences"]  # raw/sequences/NN/... whether or not the zip has a top folder
  instructions: >-
    No account is needed, but the full address is not recorded: open the download page
    http://www.poss.pku.edu.cn/download.html and fetch SemanticPOSS_dataset.zip
    (2,410,727,418 bytes). One third party found that a plain GET hung and bounded HTTP Range
    requests were needed (a download manager that splits the transfer works). Or unzip it so
    that raw/sequences/00..05/ hold velodyne/, labels/ and tag/.
  notes: >-
    Download page http://www.poss.pku.edu.cn/download.html; one zip
    .../OpenDataResource/SemanticPOSS/SemanticPOSS_dataset.zip of 2,410,727,418 bytes (full
    address not recorded); a third party needed no account but had to use bounded HTTP Range
    requests because a plain GET hung [3P]. Layout sequences/NN/{velodyne/*.bin,
    labels/*.label, tag/*.tag, calib.txt, poses.txt, instances.txt}. .bin float32 x y z
    intensity (scale undocumented, apparently raw); .label uint32, semantic id in the low
    16 bits; .tag one byte per cell of a 40 x 1800 grid, True where a point is (scatter the
    points into the True cells to rebuild the range image) [L]. 2,988 scans [3P]; the thesis
    says 6 parts of 500 frames. Sequence 00 starts at 000000, sequences 01-05 at 000001 [3P].
    Raw id 20 occurs although read_data.py omits it [3P]. SPLIT DISAGREEMENT: Theia api train
    1,4,5 / valid 0 / test 2; CENet train 0,1,3,4,5 / valid 2 / test 2; PCB-RandNet train
    0,1,2,4,5 / valid 3 / test 3. The thesis: "Part 3 is used for testing and the rest is for
    training"; counting parts from 1, part 3 = sequence 02 (matches Theia/CENet and a third
    party calling 02 "the SemanticPOSS test sequence"), so test = 02, train = the other five.
    CLASS MAPS: the thesis text lists 14 classes (unlabeled + 13), the CENet/Theia map
    (learning14 here); its Table 3.7 reports exactly 11 classes (no trashcan, no cone/stone),
    the PCB-RandNet 11-class set in the same order (learning11 here). The thesis builds
    64 x N range images although the sensor has 40 lines. Range-image config (CENet poss.yml):
    fov +7 / -16 deg, 40 x 1800, max_points 72000. The entry's projection follows the thesis:
    64 rows over +7 / -16 deg (0.36 deg a row; the 40 beams are about 0.59 deg apart), so
    about 40 of the 64 rows hold points and the others stay empty (masked pixels). Measured on
    synthetic 40-beam frames, beams evenly spaced over that fov: 42 rows used, 22 of 64 empty
    (34 %) [M]; real frames differ where the Pandora's beams are not evenly spaced.
location: "${PCSS_DATASETS_ROOT}/semanticposs/raw"
format: kitti
read: {}                     # points are not stored as a fixed grid; the 40 x 1800 grid is in tag/*.tag
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: sensor frame
tiling: {mode: frames}
# Range-image field of view: CENet poss.yml; 64 rows as the thesis (see source notes).
projection: {fov_up: 7.0, fov_down: -16.0}
classes:                     # raw ids (Theia-4869/semantic-poss-api and CENet semantic-poss.yaml)
  0: unlabeled
  1: not_know                # CENet only
  4: person                  # "1 person"
  5: persons                 # "2+ person"
  6: rider
  7: car
  8: trunk
  9: plants
  10: traffic_sign_standing  # traffic sign 1
  11: traffic_sign_hanging   # traffic sign 2
  12: traffic_sign_high      # traffic sign 3 (high/big hanging)
  13: pole
  14: trashcan
  15: building
  16: cone_stone
  17: fence
  18: wrong_label_1          # "not know" in CENet
  19: wrong_label_2
  20: wrong_label_3
  21: bike
  22: ground
class_maps:
  learning14:
    description: >-
      CENet / Theia 14-class learning map: learning id k (1..13) -> index k-1 here; unlabeled,
      not-know and wrong labels -> ignore. Thesis names: people, ..., road (= ground).
    names: [person, rider, car, trunk, plants, traffic_sign, pole, trashcan, building, cone_stone, fence, bike, ground]
    ignore: -1
    map: {4: 0, 5: 0, 6: 1, 7: 2, 8: 3, 9: 4, 10: 5, 11: 5, 12: 5, 13: 6, 14: 7, 15: 8, 16: 9, 17: 10, 21: 11, 22: 12}
  learning11:
    description: >-
      PCB-RandNet 11-class map (trashcan, cone/stone -> ignore); the class set and order of
      the thesis's Table 3.7
    names: [person, rider, car, trunk, plants, traffic_sign, pole, building, fence, bike, ground]
    ignore: -1
    map: {4: 0, 5: 0, 6: 1, 7: 2, 8: 3, 9: 4, 10: 5, 11: 5, 12: 5, 13: 6, 15: 7, 17: 8, 21: 9, 22: 10}
default_class_map: learning14
splits:
  train:
    - {files: ["sequences/00/velodyne/*.bin"]}
    - {files: ["sequences/01/velodyne/*.bin"]}
    - {files: ["sequences/03/velodyne/*.bin"]}
    - {files: ["sequences/04/velodyne/*.bin"]}
    - {files: ["sequences/05/velodyne/*.bin"]}
  test: [{files: ["sequences/02/velodyne/*.bin"]}]
unknowns:
  - "which sequence the thesis's 'part 3' is (02 assumed, parts counted from 1)"
  - "which class map the thesis trained with (text: 14 classes; Table 3.7: 11)"
  - "how the thesis made 64-row range images from a 40-line sensor"
  - "intensity scale"
  - "full download address of the zip"
