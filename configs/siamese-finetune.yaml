# Fine-tuning a trained siamese (`INIT_FROM=models/siamese.ecml`, or `ecml train --init-from`):
# configs/siamese-cpu-budget.yaml with a 5x smaller learning rate (1e-4), to test whether smaller
# steps keep the held-out tail from wandering as it did at 5e-4 (the model notes in CHANGELOG.md).
# The dense two-tower energy (`--model siamese`, the paper's Siamese baseline done densely) on a
# 2-core CPU budget. One pass of each tower scores every position of a 128-px window (a +-32 px
# dense grid: 4,225 candidates per frame, all negatives but the truth) plus 16 random distant
# tiles; the loss is the cross-entropy of the true position (softmax over the whole volume).
# Validation searches exhaustively: the dense energy scores a 192-px map at 21 headings at once.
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
  lr: 0.0001
  loss: ce
  batch_frames: 4
  score_chunk: 32
  bf16: false
schedule:
  epochs: 100
  checkpoint_every: 50
  val_every: 200
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
