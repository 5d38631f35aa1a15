# The dense two-tower energy continued from the shipped weights (INIT_FROM=models/siamese.ecml),
# a fifth ensemble member: 16 of its distant negatives are centred on other training frames'
# positions (on roads, which a "the vehicle is on a road" prior cannot tell from the truth), another
# seed (data order, candidates), cosine learning rate 5e-4 -> 5e-5 over 2,200 steps and a moving
# average of the weights (model.ecml; model-raw.ecml the last weights). Otherwise
# configs/siamese-ema.yaml.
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
  on_route: 16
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
  steps: 2200
  checkpoint_every: 50
  val_every: 200
  keep_checkpoints: 3
  seed: 2
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
