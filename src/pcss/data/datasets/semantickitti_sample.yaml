# Real scan sample: one SemanticKITTI frame. A sample: used where its files are, fetched by `snakemake samples`.
name: semantickitti_sample
description: >-
  One SemanticKITTI frame (sequence 00, scan 000000, Velodyne HDL-64E, 124,668 points), for
  tests and the range-image demo. Not a thesis dataset; the reference format for scans.
kind: scans
sensor: Velodyne HDL-64E
source:
  page: unknown
  urls:
    - "https://s3.eu-central-1.amazonaws.com/avg-kitti/data_odometry_velodyne.zip"
    - "http://semantic-kitti.org/assets/data_odometry_labels.zip"
  registration: false
  licence: "CC BY-NC-SA 3.0 (the sample's README); SemanticKITTI itself CC BY-NC-SA 4.0 (third-party report), KITTI CC BY-NC-SA 3.0"
  citation: >-
    chenfengxu714/SqueezeSegV3 @ d12c16312e4f634bcf844200b6de87bf841575ca,
    sample_data/sequences/00/velodyne/000000.{bin,label}; data SemanticKITTI
  notes: >-
    Layout sequences/NN/{velodyne/*.bin, labels/*.label}; the sample keeps the 00/velodyne and
    00/labels folders without "sequences/". Labels carry instance ids in the high 16 bits.
    Points are not stored as a grid (unlike the RELLIS Ouster frames), so read has no grid.
    The urls are the full dataset's (Open3D-ML download script), not this sample's.
location: "${PCSS_SHARED_DATA}"
sample:
  licence: "CC BY-NC-SA 3.0 (non-commercial; SemanticKITTI data): fetched from its source, never redistributed by pcss"
  files:
    - path: scans/semantickitti/00/velodyne/000000.bin
      url: "https://raw.githubusercontent.com/chenfengxu714/SqueezeSegV3/d12c16312e4f634bcf844200b6de87bf841575ca/sample_data/sequences/00/velodyne/000000.bin"
      sha256: bf272996d5b6d25cc5589e1089137cb20a98b63bd4823a7fea5631b359f6d68c
    - path: scans/semantickitti/00/labels/000000.label
      url: "https://raw.githubusercontent.com/chenfengxu714/SqueezeSegV3/d12c16312e4f634bcf844200b6de87bf841575ca/sample_data/sequences/00/labels/000000.label"
      sha256: 7fef55d3447e5af16eec9001af713b1aeb5b73d16fc756a5f9fe13ebff83c2ca
format: kitti
read: {}
unit: m
to_metres: 1.0
offset: [0, 0, 0]
crs: sensor frame
tiling: {mode: frames}
# Range-image field of view of the HDL-64E (PRBonn/lidar-bonnetal arch configs, RangeNet++).
projection: {fov_up: 3.0, fov_down: -25.0}
# Raw ids and learning_map: PRBonn/semantic-kitti-api config/semantic-kitti.yaml (the same
# table as isl-org/Open3D-ML ml3d/datasets/_resources/semantic-kitti.yaml, read here).
classes:
  0: unlabeled
  1: outlier
  10: car
  11: bicycle
  13: bus
  15: motorcycle
  16: on_rails
  18: truck
  20: other_vehicle
  30: person
  31: bicyclist
  32: motorcyclist
  40: road
  44: parking
  48: sidewalk
  49: other_ground
  50: building
  51: fence
  52: other_structure
  60: lane_marking
  70: vegetation
  71: trunk
  72: terrain
  80: pole
  81: traffic_sign
  99: other_object
  252: moving_car
  253: moving_bicyclist
  254: moving_person
  255: moving_motorcyclist
  256: moving_on_rails
  257: moving_bus
  258: moving_truck
  259: moving_other_vehicle
class_maps:
  learning19:
    description: >-
      the standard SemanticKITTI learning_map: learning id k (1..19) -> index k-1 here;
      learning id 0 (unlabeled, outlier, other-structure, other-object) -> ignore
    names: [car, bicycle, motorcycle, truck, other_vehicle, person, bicyclist, motorcyclist,
            road, parking, sidewalk, other_ground, building, fence, vegetation, trunk, terrain,
            pole, traffic_sign]
    ignore: -1
    map:
      10: 0      # car
      11: 1      # bicycle
      13: 4      # bus -> other-vehicle
      15: 2      # motorcycle
      16: 4      # on-rails -> other-vehicle
      18: 3      # truck
      20: 4      # other-vehicle
      30: 5      # person
      31: 6      # bicyclist
      32: 7      # motorcyclist
      40: 8      # road
      44: 9      # parking
      48: 10     # sidewalk
      49: 11     # other-ground
      50: 12     # building
      51: 13     # fence
      60: 8      # lane-marking -> road
      70: 14     # vegetation
      71: 15     # trunk
      72: 16     # terrain
      80: 17     # pole
      81: 18     # traffic-sign
      252: 0     # moving-car -> car
      253: 6     # moving-bicyclist -> bicyclist
      254: 5     # moving-person -> person
      255: 7     # moving-motorcyclist -> motorcyclist
      256: 4     # moving-on-rails -> other-vehicle
      257: 4     # moving-bus -> other-vehicle
      258: 3     # moving-truck -> truck
      259: 4     # moving-other-vehicle -> other-vehicle
default_class_map: learning19
# One frame only: train and test are the same frame, for smoke tests (scores on it mean nothing).
splits:
  train: [{files: ["scans/semantickitti/00/velodyne/*.bin"]}]
  test: [{files: ["scans/semantickitti/00/velodyne/*.bin"]}]
unknowns: []
