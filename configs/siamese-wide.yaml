# The dense two-tower energy continued from the shipped weights (INIT_FROM=models/siamese.ecml)
# with a wide dense window: all 16,641 positions within +-64 px of the truth are negatives in one
# pass (the +-32 px of configs/siamese-cpu-budget.yaml cover less than half of a 192-px search
# map's offsets), the window allowed past the map's border with its off-map tiles masked
# (candidates.mask_off_map), so no frame near a border is dropped. Cosine learning rate
# 5e-4 -> 5e-5 over 4,000 steps and a weight average (decay 0.998) as in configs/siamese-ema.yaml.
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
  dense_radius_px: 64
  mask_off_map: true
  random: 16
  random_min_distance_px: 32
optim:
  lr: 0.0005
  loss: ce
  batch_frames: 4
  score_chunk: 32
  bf16: false
  lr_schedule: cosine
  lr_min: 0.00005
  ema_decay: 0.998
schedule:
  epochs: 100
  steps: 4000
  checkpoint_every: 50
  val_every: 200
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
