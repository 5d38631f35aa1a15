# The dense two-tower energy continued from the shipped weights (INIT_FROM=models/siamese.ecml)
# with a cosine learning rate (5e-4 -> 5e-5 over 2,500 steps) and an exponential moving average of
# the weights (decay 0.998, about the last 500 steps): model.ecml is the average, model-raw.ecml
# the last weights. Otherwise configs/siamese-cpu-budget.yaml.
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
  steps: 2500
  checkpoint_every: 50
  val_every: 200
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
