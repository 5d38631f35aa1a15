# The dense two-tower energy continued from the shipped weights (INIT_FROM=models/siamese.ecml) on
# twice the scans of the same training places: each place simulated with the fixed training
# sensor and again with a sensor drawn per frame (scripts/heldout_protocol.sh TRAIN_SENSOR=both:
# 16-128 beams, 1.4-2.4 m high, range noise, dropout, occluded sectors), so that the lidar side
# varies while the places stay. The test sensor (64 beams, 2.03 m) is neither. A low learning
# rate (2e-4 -> 2e-5, cosine) and a weight average, as in configs/siamese-mined.yaml.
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
  steps: 2000
  checkpoint_every: 50
  val_every: 500
  keep_checkpoints: 3
  seed: 3
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
