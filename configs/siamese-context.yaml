# The dense two-tower energy with a lidar template larger than the map tile: the BEV is 128 px
# (234 m) around the vehicle while the tile, and so every position searched, stays 64 px. The
# template's 32-px context on each side is correlated with the map around the tile (zero features
# past the map's edge, each score the mean over the pixels on the map: model/siamese.h
# ScoreWithContext). Why: on industrial-test the 64-px BEV holds 107 occupied cells on average and
# the misses 47-82 (experiments/older-heldout-protocol/bev-context-industrial-misses-s12.txt); a 128-px BEV of the same scans
# holds 265. Continued from the shipped weights (INIT_FROM=models/siamese.ecml: the towers are
# convolutions, the same weights make a template of any size) on the protocol's training places,
# fixed training sensor, with a low learning rate and a weight average as configs/siamese-rsensor-mix.yaml.
# Each example's window is grown by the 32-px context (Example::context_window), so that every
# dense position's template lies on real map: cut to the template's size, the window had the
# truth alone meet no zero features, which a model learns instead of the map.
data:
  val_fraction: 0.08
  max_val_frames: 12
  heading_noise_deg: 2
model:
  arch: siamese
  tile_px: 64
  bev_px: 128
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 32
  random: 16
  random_min_distance_px: 32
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
  steps: 900
  checkpoint_every: 50
  val_every: 500
  keep_checkpoints: 3
  seed: 3
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
