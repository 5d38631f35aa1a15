# The paper's classifier baseline (`--model classifier`): ECML-CNN's ResNet over the lidar +
# satellite pair, its output a match logit, trained with binary cross-entropy on the true tile
# against random distant tiles (no near-truth negatives: a match / no-match classifier, as in
# the paper). Its logit is the score the search ranks poses by.
data:
  val_fraction: 0.08
  max_val_frames: 4
  heading_noise_deg: 2
model:
  arch: classifier
  arch_options: {final_relu: false}
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 0
  random: 63
  random_min_distance_px: 24
optim:
  lr: 0.0005
  loss: bce
  batch_frames: 4
  score_chunk: 64
  bf16: false
schedule:
  epochs: 100
  checkpoint_every: 25
  val_every: 100
  keep_checkpoints: 3
  seed: 1
  threads: 2
validation:
  map_px: 96
  heading_noise_deg: 10
  search: two-stage
