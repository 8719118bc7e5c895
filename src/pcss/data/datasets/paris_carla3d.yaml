# Paris-CARLA-3D, real part "Paris" only (thesis Chapter 4). Facts: DATASETS.md section 8, thesis 4.4.1.3.
name: paris_carla3d
description: >-
  Paris-CARLA-3D, real part (Paris): six coloured MLS clouds S0-S5 of about 10 M points each
  (about 60 M), three streets of central Paris; 23 CARLA 0.9.10 semantic classes.
kind: mls
sensor: Velodyne HDL-32 inclined at 45 degrees, with a Ladybug5 360-degree camera
source:
  page: "https://npm3d.fr/paris-carla-3d"
  urls: []
  registration: false
  licence: CC BY-NC-ND 3.0
  citation: "Deschaud et al., Paris-CARLA-3D, Remote Sensing 13(22), 2021, doi:10.3390/rs13224713"
  archives:
    - name: paris_carla3d_paris.zip
      url: unknown
      sha256: unknown
      size: unknown
      anchors: ["*.ply"]      # every PLY lands in raw/
      note: "a name of our choosing: the distribution's own archive and file names are not recorded"
  instructions: >-
    No account, but a password: the NPM3D page https://npm3d.fr/paris-carla-3d publishes the
    password of its Nextcloud share. Download the six real Paris clouds (S0..S5) and put the
    PLY files in raw/ (their names must contain S0..S5, see splits), or zip them as
    paris_carla3d_paris.zip into downloads/.
  notes: >-
    Page: npm3d.fr "paris-carla-3d" (archived static copy at /paris-carla-3d/) [3P]. The legacy
    distribution is a Nextcloud share protected by a password published on the page [3P]
    (hence registration false: no account, but a password). Only the real part was used by
    the thesis (the synthetic CARLA part, about 700 M points, 5.8 km, is not listed here). PLY
    fields of the Paris files are not confirmed: a Pointcept-style third-party loader reads
    x, y, z, red, green, blue, intensity, semantic (uint32), instance (uint32) [3P]; the read
    map follows it. Ids are CARLA 0.9.10 semantic tags: newer CARLA releases renumber them
    Cityscapes-style, do not take a table from current CARLA docs. The thesis's Tables 4.5-4.6
    report 16 rows: unlabeled, building, fence, other, pedestrian, pole, road line, road,
    sidewalk, vegetation, vehicles, traffic sign, static, traffic light, dynamic, terrain
    (unlabeled is scored as a class, mIoU over all 16); wall, sky, ground, bridge, rail track,
    guard rail and water do not appear. (Table 4.6's unlabeled row repeats its terrain row, apparently a
    copy slip in the thesis.) Split: the archived results tables score S0 and S3,
    so those are the test clouds; the training list is not stated anywhere (S1, S2, S4, S5
    presumed) [3P].
location: "${PCSS_DATASETS_ROOT}/paris_carla3d/raw"
format: ply
read:
  fields:
    x: x
    y: y
    z: z
    red: red
    green: green
    blue: blue
    intensity: intensity
    label: semantic
    instance: instance
unit: unknown
to_metres: 1.0          # placeholder: the unit is not stated in the sources read
offset: [0, 0, 0]
crs: unknown
tiling: {mode: grid, size: 50, buffer: 3}
classes:                # CARLA 0.9.10 semantic tags
  0: unlabeled
  1: building
  2: fences
  3: other
  4: pedestrian
  5: pole
  6: road_lines
  7: road
  8: sidewalk
  9: vegetation
  10: vehicle
  11: wall
  12: traffic_sign
  13: sky
  14: ground
  15: bridge
  16: rail_track
  17: guard_rail
  18: traffic_light
  19: static
  20: dynamic
  21: water
  22: terrain
class_maps:
  thesis16:
    description: >-
      the 16 classes of the thesis's Tables 4.5-4.6, in table order, unlabeled included as a
      scored class (as the tables do); the 7 tags absent from the tables -> ignore
    names: [unlabeled, building, fence, other, pedestrian, pole, road_line, road, sidewalk,
            vegetation, vehicles, traffic_sign, static, traffic_light, dynamic, terrain]
    ignore: -1
    map: {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 5, 6: 6, 7: 7, 8: 8, 9: 9, 10: 10, 12: 11, 19: 12, 18: 13, 20: 14, 22: 15}
  carla23:
    description: all 23 CARLA 0.9.10 tags, unlabeled ignored (not the thesis's scoring)
    names: [building, fences, other, pedestrian, pole, road_lines, road, sidewalk, vegetation,
            vehicle, wall, traffic_sign, sky, ground, bridge, rail_track, guard_rail,
            traffic_light, static, dynamic, water, terrain]
    ignore: -1
    map: {1: 0, 2: 1, 3: 2, 4: 3, 5: 4, 6: 5, 7: 6, 8: 7, 9: 8, 10: 9, 11: 10, 12: 11, 13: 12, 14: 13, 15: 14, 16: 15, 17: 16, 18: 17, 19: 18, 20: 19, 21: 20, 22: 21}
default_class_map: thesis16
splits:
  train:
    - {files: ["*S1*.ply"], note: "presumed (no source lists the training clouds); file names unknown, pattern assumes the cloud name S1 is in it"}
    - {files: ["*S2*.ply"], note: "presumed; file names unknown"}
    - {files: ["*S4*.ply"], note: "presumed; file names unknown"}
    - {files: ["*S5*.ply"], note: "presumed; file names unknown"}
  test:
    - {files: ["*S0*.ply"], note: "S0 scored in the archived results tables; file names unknown"}
    - {files: ["*S3*.ply"], note: "S3 scored in the archived results tables; file names unknown"}
unknowns:
  - "file names of the six Paris clouds (split patterns assume S0..S5 appear in them)"
  - "the training list (S1, S2, S4, S5 presumed) and whether a validation cloud was held out"
  - "PLY fields and dtypes of the real Paris files (third-party loader only)"
  - "coordinate unit, offset and CRS"
  - "direct download address and the share password"
  - "whether the thesis ignored or merged the 7 tags absent from its tables"
