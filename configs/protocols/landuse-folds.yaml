# Spatial cross-validation by land use: `ecml eval --protocol configs/protocols/landuse-folds.yaml`.
#
# autzen-west (shared/data/autzen-west, 630 m x 1,366 m of one airborne survey) is cut into three
# north-south bands of different land use. Each fold tests on one band and trains on the parts of
# the survey at least `min_gap_m` away from it; every raster is physically cropped (GDAL, the
# files' own grid), so a fold's training never reads a pixel of its gap or its test band.
# Boxes are [west, north, east, south] in metres from the survey's north-west corner.
# Procedural worlds are held out by kind (a kind no training place has) and by seed; the real
# route of the ECML authors' vehicle is a row of its own. Test scans come from the 64-beam test
# sensor, training scans from the 32-beam training sensor: no training run saw the test sensor.
#
# A fold's `adapt` places are other drives of its test band with the training sensor, for the
# adaptation recipe (`ecml train --protocol FILE --fold NAME --adapt --init-from MODEL`).
#
# Roles: `validation` folds choose settings (ensembles, views, checkpoints, thresholds);
# a `test` fold is evaluated once per shipped model. `stadium` has chosen settings many times
# (it is the older protocol's test part, scripts/heldout_protocol.sh), so it is a validation fold.
name: landuse-folds
data_dir: /tmp/ecml-protocol-data      # prepared places (crops, simulations); --protocol-data overrides
min_gap_m: 200

evaluation:
  waypoints: 30
  map_px: 192
  heading_noise_deg: 10
  seed: 1

sensors:
  train: {beams: 32, azimuth_step_deg: 0.35, max_elevation_deg: 10.67, min_elevation_deg: -30.67,
          sensor_height_m: 1.73, spacing_m: 3}
  test: {beams: 64, azimuth_step_deg: 0.17, max_elevation_deg: 2, min_elevation_deg: -24.8,
         sensor_height_m: 2.03, spacing_m: 5}

rasters:
  autzen-west: "${shared}/data/autzen-west"

# Every place is prepared once into data_dir/NAME (a raster crop also into data_dir/NAME-world).
places:
  stadium-test: {raster: autzen-west, box_m: [0, 0, 630, 420], sensor: test, seed: 31, drives: 40, frames: 30}
  stadium-train: {raster: autzen-west, box_m: [0, 622, 630, 1366], sensor: train, seed: 21, drives: 30, frames: 50}
  fields-test: {raster: autzen-west, box_m: [0, 600, 630, 980], sensor: test, seed: 31, drives: 40, frames: 30}
  fields-train: {raster: autzen-west, box_m: [0, 0, 630, 400], sensor: train, seed: 21, drives: 30, frames: 50}
  river-test: {raster: autzen-west, box_m: [0, 986, 630, 1366], sensor: test, seed: 31, drives: 40, frames: 30}
  river-train: {raster: autzen-west, box_m: [0, 0, 630, 786], sensor: train, seed: 21, drives: 30, frames: 50}
  # Other drives of each test band with the training sensor: what a user adapting a model to their
  # own area has (`ecml train --protocol ... --fold NAME --adapt --init-from MODEL`).
  stadium-adapt: {raster: autzen-west, box_m: [0, 0, 630, 420], sensor: train, seed: 41, drives: 16, frames: 30}
  fields-adapt: {raster: autzen-west, box_m: [0, 600, 630, 980], sensor: train, seed: 41, drives: 16, frames: 30}
  river-adapt: {raster: autzen-west, box_m: [0, 986, 630, 1366], sensor: train, seed: 41, drives: 16, frames: 30}
  industrial-test: {procedural: industrial, sensor: test, seed: 101, drives: 4, frames: 60}
  suburb-test: {procedural: suburb, sensor: test, seed: 102, drives: 4, frames: 60}
  suburb-train: {procedural: suburb, sensor: train, seed: 22, drives: 2, frames: 90}
  town-train: {procedural: town, sensor: train, seed: 23, drives: 2, frames: 90}
  forest-train: {procedural: forest, sensor: train, seed: 24, drives: 2, frames: 90}
  desert-train: {procedural: desert, sensor: train, seed: 25, drives: 2, frames: 90}
  ecml-route: {route: "${shared}/fixtures/ecml-sample/2_2024-02-15-14-03-43_0"}

folds:
  - name: stadium
    role: validation
    land_use: stadium, arena, campus buildings, parking lots, sports fields
    test: stadium-test
    train: [stadium-train, suburb-train, town-train, forest-train, desert-train]
    adapt: [stadium-adapt]
  - name: fields
    role: test
    land_use: open fields, dirt paths, scattered trees and tree belts (the most open ground)
    test: fields-test
    train: [fields-train, suburb-train, town-train, forest-train, desert-train]
    adapt: [fields-adapt]
  - name: river
    role: test
    land_use: river, riverside tree belt, bridge, fields and a few houses
    test: river-test
    train: [river-train, suburb-train, town-train, forest-train, desert-train]
    adapt: [river-adapt]
  - name: industrial
    role: test
    land_use: procedural industrial estate (a kind no training place has)
    test: industrial-test
    train: [stadium-train, suburb-train, town-train, forest-train, desert-train]
  - name: suburb-seed
    role: validation
    land_use: procedural suburb of an unseen seed
    test: suburb-test
    train: [stadium-train, suburb-train, town-train, forest-train, desert-train]
  - name: real-route
    role: test
    land_use: real lidar of the ECML authors' vehicle on their satellite map (Massachusetts)
    test: ecml-route
    train: [stadium-train, suburb-train, town-train, forest-train, desert-train]
