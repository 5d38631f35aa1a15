# ECML-CT (CCT-2/3x2) as the paper trains it: 64-px tiles at 1.83 m/px, occupancy BEV (z > 0),
# N_S = 1,089 dense + 330 random candidates, L1 on the expected tile, Adam 5e-4, 2 frames/step.
# `ecml train --config configs/ecml-ct.yaml --data SIMOUT --out OUT`; flags override any value.
data:
  frame_stride: 1
  val_fraction: 0.1
  max_val_frames: 20
  heading_noise_deg: 0
model:
  arch: ecml-ct
  arch_options: {}
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  height_reference: sensor
  min_height_m: 0
  norm_frames: 64
candidates:
  dense_radius_px: 16
  random: 330
  random_min_distance_px: 32
augment:
  rotate90: true
  flip: true
  brightness: 0.1
  contrast: 0.1
  saturation: 0.1
optim:
  lr: 0.0005
  weight_decay: 0
  loss: l1
  batch_frames: 2
  score_chunk: 32
  bf16: false
schedule:
  epochs: 10
  steps: 0
  time_limit_min: 0
  checkpoint_every: 50
  keep_checkpoints: 3
  log_every: 1
  val_every: 0
  seed: 1
  threads: 2
  device: cpu
validation:
  map_px: 192
  heading_noise_deg: 10
  search: two-stage
  stride_px: 3
  stride_deg: 2
  top_k: 10
  frames: 0
