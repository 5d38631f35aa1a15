# The paper's RSL-Net baseline (`--model rsl`): a U-Net generates a lidar BEV from the satellite
# image, trained with L1 against the real BEV of aligned pairs (occupied and empty pixels weighted
# equally, `generator-l1`); a pose scores the normalised cross-correlation of the rotated online
# BEV with the generated BEV under its tile. No candidate is scored in training: each frame
# generates a 96-px window around its true tile (the 16-px margin gives the generator context at
# the tile's border) and compares its centre with the BEV. Validation searches exhaustively (RSL
# is dense: the map is generated once, every pose correlated at once).
data:
  val_fraction: 0.08
  max_val_frames: 12
  heading_noise_deg: 2
model:
  arch: rsl
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 16
  random: 0
optim:
  lr: 0.0005
  loss: generator-l1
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
