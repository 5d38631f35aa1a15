# The dense two-tower energy continued from the shipped weights (INIT_FROM=models/siamese.ecml)
# with hard negatives mined from its own energy surface (train/hard_negatives.h): every 250 steps
# each training frame's map is scored densely at the frame's true heading, and the 32 best
# positions at least 33 px from the truth and 8 px apart are kept; every example draws 16 of them
# besides its +-32 px window and 16 random distant tiles. Aimed at industrial-test's confusions
# with other places of its map (59-105 px away, beyond the window). A lower learning rate than
# the earlier continuations (2e-4 -> 2e-5, cosine) and a weight average, since those drifted away
# from the shipped model. Otherwise configs/siamese-ema.yaml.
data:
  val_fraction: 0.08
  max_val_frames: 12
  heading_noise_deg: 2
model:
  arch: siamese
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 32
  random: 16
  random_min_distance_px: 32
  mined: 16
  mine_every: 250
  mine_pool: 32
  mine_separation_px: 8
optim:
  lr: 0.0002
  loss: ce
  batch_frames: 4
  score_chunk: 32
  bf16: false
  lr_schedule: cosine
  lr_min: 0.00002
  ema_decay: 0.998
schedule:
  epochs: 100
  steps: 1500
  checkpoint_every: 50
  val_every: 250
  keep_checkpoints: 3
  seed: 3
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
