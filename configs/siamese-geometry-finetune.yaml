# Fine-tuning a siamese trained with the geometry head (configs/siamese-geometry.yaml) on a user's
# own drives: configs/siamese-finetune.yaml (learning rate 1e-4) with the head and its auxiliary
# loss kept, so that `--init-from` accepts such a model. The loss needs `occupancy.tif` beside each
# drive's map (what `ecml simulate` writes from a DSM/DTM); drives without it train the energy only.
data:
  val_fraction: 0.08
  max_val_frames: 12
  heading_noise_deg: 2
model:
  arch: siamese
  arch_options: {geometry_head: 1}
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
  geometry_weight: 1.0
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
