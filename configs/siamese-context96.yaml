# experiments/superseded-models/siamese-context96.ecml: configs/siamese-context.yaml with a 96-px BEV (176 m) and 1,500
# steps. That model was trained by commit ee1ad3c, before examples grew their window by the
# context (below); the current code grows it. models/siamese-context96-v2.ecml (ecml localize's
# default partner): this file again, by the current code, with both training
# sensors (TRAIN_SENSOR=both scripts/heldout_protocol.sh; the model notes in CHANGELOG.md). The siamese-context family: the BEV is larger than
# the tile (here 96 px) while the tile, and so every position searched, stays 64 px. The
# template's context (16 px here, 32 at 128) on each side is correlated with the map around the tile (zero features
# past the map's edge, each score the mean over the pixels on the map: model/siamese.h
# ScoreWithContext). Why: on industrial-test the 64-px BEV holds 107 occupied cells on average and
# the misses 47-82 (experiments/older-heldout-protocol/bev-context-industrial-misses-s12.txt); a 128-px BEV of the same scans
# holds 265 (96 px: 207). Continued from the shipped weights (INIT_FROM=models/siamese.ecml: the towers are
# convolutions, the same weights make a template of any size) on the protocol's training places,
# fixed training sensor, with a low learning rate and a weight average as configs/siamese-rsensor-mix.yaml.
# Each example's window is grown by the context (Example::context_window), so that every
# dense position's template lies on real map: cut to the template's size, the window had the
# truth alone meet no zero features, which a model learns instead of the map.
data:
  val_fraction: 0.08
  max_val_frames: 12
  heading_noise_deg: 2
model:
  arch: siamese
  tile_px: 64
  bev_px: 96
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
  steps: 1500
  checkpoint_every: 50
  val_every: 500
  keep_checkpoints: 3
  seed: 3
  threads: 2
validation:
  map_px: 192
  heading_noise_deg: 10
  search: exhaustive
