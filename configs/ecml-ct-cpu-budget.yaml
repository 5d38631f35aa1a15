# ECML-CT on a 2-core CPU budget (about an hour): the same model and loss as configs/ecml-ct.yaml,
# fewer candidates per frame (a +-8 px dense grid = 289 tiles + 48 random) so that a frame costs
# ~4x less, and smaller validation maps. Used by scripts/train_shipped_model.sh.
data:
  val_fraction: 0.08
  max_val_frames: 8
  heading_noise_deg: 2
model:
  arch: ecml-ct
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
candidates:
  dense_radius_px: 8
  random: 48
  random_min_distance_px: 24
optim:
  lr: 0.0005
  loss: l1
  batch_frames: 2
  score_chunk: 128
schedule:
  epochs: 100
  checkpoint_every: 20
  val_every: 40
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 96
  heading_noise_deg: 10
  search: two-stage
