# ECML-CT (CCT-2/3x2, unchanged) on a 2-core CPU budget of under an hour: the same model and
# loss as configs/ecml-ct.yaml, but far fewer candidates per frame (a +-4 px dense grid = 81
# tiles + 32 random instead of 1,089 + 330), bf16 autocast in chunks of 32 pairs, and small,
# rare validations. Used by scripts/train_shipped_model.sh; its log records pairs/s.
data:
  val_fraction: 0.08
  max_val_frames: 3
  heading_noise_deg: 2
model:
  arch: ecml-ct
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 4
  random: 32
  random_min_distance_px: 24
optim:
  lr: 0.0005
  loss: l1
  batch_frames: 2
  score_chunk: 32
  bf16: true
schedule:
  epochs: 100
  checkpoint_every: 10
  val_every: 40
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 80
  heading_noise_deg: 10
  search: two-stage
