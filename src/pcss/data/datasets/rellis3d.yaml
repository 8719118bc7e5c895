# RELLIS-3D (thesis Chapter 3, spelt "RELIS-3D" there). Facts: DATASETS.md section 5, thesis 3.4.1.1.
name: rellis3d
description: >-
  RELLIS-3D off-road multimodal dataset (Texas A&M Rellis campus): 13,556 annotated Ouster
  OS1-64 LiDAR scans in 5 sequences (00000-00004), SemanticKITTI layout; 14 learning classes.
kind: scans
sensor: Ouster OS1 64-channel
source:
  page: "https://github.com/unmannedlab/RELLIS-3D"
  urls: []
  registration: false
  licence: CC BY-NC-SA 3.0
  citation: "RELLIS-3D, unmannedlab/RELLIS-3D README (thesis ref. [92])"
  # The three archives the conversion needs (scans, labels, split lists); poses, images and
  # the Velodyne clouds are not used. Anchors put every file where the README's layout has it
  # (raw/ = the Rellis-3D folder: pt_*.lst and 0000N/...), whatever top folder a zip has.
  archives:
    - name: Rellis_3D_os1_cloud_node_kitti_bin.zip
      url: unknown            # Google Drive links of the README, not recorded
      sha256: unknown
      size: unknown           # the README says 14 GB
      anchors: ["0000[0-4]"]
    - name: Rellis_3D_os1_cloud_node_semantickitti_label_id_20210614.zip
      url: unknown
      sha256: unknown
      size: unknown           # the README says 174 MB
      anchors: ["0000[0-4]"]
      note: "name from a third party, without extension; .zip assumed"
    - name: Rellis_3D_split.zip
      url: unknown
      sha256: unknown
      size: unknown           # the README says 75 KB
      anchors: ["pt_*.lst"]
      note: "a name of our choosing: the split-file archive's own name is not recorded"
  instructions: >-
    No registration: the README (https://github.com/unmannedlab/RELLIS-3D) links the archives on
    Google Drive (Baidu Pan mirror, code 4gk3; if the Drive quota blocks, e-mail
    maskjp@tamu.edu). Fetch the Ouster SemanticKITTI-format scans, the Ouster annotations
    (SemanticKITTI, the 2021-06-14 labels) and the Ouster split file, and name them as below;
    or unpack them so that raw/ holds pt_train.lst, pt_val.lst, pt_test.lst and
    0000N/os1_cloud_node_kitti_bin/, 0000N/os1_cloud_node_semantickitti_label_id/.
  notes: >-
    Google Drive links in the README, Baidu Pan mirror (code 4gk3); if the Drive quota blocks,
    e-mail maskjp@tamu.edu. Archives: Ouster SemanticKITTI format 14 GB
    (Rellis_3D_os1_cloud_node_kitti_bin.zip), Ouster annotations 174 MB
    (Rellis_3D_os1_cloud_node_semantickitti_label_id_20210614), poses 174 MB, split file 75 KB
    (archive names [3P]). Layout: pt_train.lst, pt_val.lst, pt_test.lst and
    0000N/{os1_cloud_node_kitti_bin, os1_cloud_node_semantickitti_label_id, vel_cloud_node_*,
    calib.txt, poses.txt}. Each list line is "<scan_rel_path> <label_rel_path>", relative to
    the dataset root (location here). .bin float32 x y z intensity (Ouster intensity = PLY
    intensity / 65535); .label uint32, semantic id in the low 16 bits. Ouster frames hold a
    fixed 131,072 points (64 x 2048), 41 % of them (0,0,0) no-returns [M]; stored column-major
    (ring fastest; measured on the sample frame). A recursive **/*.bin glob also picks up the Velodyne clouds, so
    splits use the list files. The thesis splits 7,800 / 2,413 / 3,343 frames (sum 13,556);
    whether these are the official pt_*.lst sizes is not confirmed. Labels changed
    2021-06-14 (missing labels fixed); older copies differ. In rellis.yaml the learning_ignore
    name comments are shifted; the numbers are used here. Range-image config: fov +-22.5 deg,
    64 x 2048 (salsanext_ouster.yml); measured elevation -16.4..+17.0 deg [M]. The entry's
    projection is SalsaNext's +-22.5 deg: on the sample frame its 64 spherical rows put each
    ring in one row, in ring order, but the 64 rings fill only 49 rows (15 rows empty, 15 pairs
    of rings share a row); a fov of the measured span (+17.3 / -16.7 deg, half a ring spacing
    beyond the outer rings) gives row = ring for every point. pixel_grid sensor
    (pcss.range.projection.GridProjection: row = ring) avoids the question [M].
location: "${PCSS_DATASETS_ROOT}/rellis3d/raw"
format: kitti
read:
  grid: {rings: 64, columns: 2048, order: column_major}
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: sensor frame
tiling: {mode: frames}
# Range-image field of view: SalsaNext's Ouster config (+-22.5 deg); see source notes.
projection: {fov_up: 22.5, fov_down: -22.5}
classes:                     # ontology ids (benchmarks/SalsaNext/.../config/labels/rellis.yaml)
  0: void
  1: dirt
  3: grass
  4: tree
  5: pole
  6: water
  7: sky
  8: vehicle
  9: object
  10: asphalt
  12: building
  15: log
  17: person
  18: fence
  19: bush
  23: concrete
  27: barrier
  31: puddle
  33: mud
  34: rubble
class_maps:
  learning14:
    description: >-
      the SalsaNext rellis.yaml learning_map: learning id k (1..14) -> index k-1 here;
      learning id 0 (void, dirt, sky, object, asphalt, building) -> ignore. The order is the
      thesis's Table 3.8 column order.
    names: [grass, tree, pole, water, vehicle, log, person, fence, bush, concrete, barrier, puddle, mud, rubble]
    ignore: -1
    map: {3: 0, 4: 1, 5: 2, 6: 3, 8: 4, 15: 5, 17: 6, 18: 7, 19: 8, 23: 9, 27: 10, 31: 11, 33: 12, 34: 13}
default_class_map: learning14
splits:
  train: [{list_file: "pt_train.lst"}]
  val: [{list_file: "pt_val.lst"}]
  test: [{list_file: "pt_test.lst"}]
unknowns:
  - "split sizes of pt_train.lst / pt_val.lst / pt_test.lst (the thesis states 7,800 / 2,413 / 3,343; no other source)"
  - "archive layout: where the split-file archive extracts relative to the sequence folders"
  - "direct download addresses (Google Drive links not recorded)"
