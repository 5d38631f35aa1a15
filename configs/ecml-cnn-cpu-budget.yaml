# ECML-CNN (3 strided down-convs + 6 ResNet blocks, score = mean over H, W, C) on a 2-core CPU
# budget of about half an hour: the paper's loss and optimiser, with more candidates per frame
# than the ECML-CT budget run because ECML-CNN trains ~4x faster here (`ecml_bench_model
# --benchmark_filter=BM_Chunk`): a +-6 px dense grid (169 tiles) + 96 random distant tiles.
# Used by scripts/train_shipped_model.sh.
data:
  val_fraction: 0.08
  max_val_frames: 4
  heading_noise_deg: 2
model:
  arch: ecml-cnn
  # No ReLU after the last block: with it, a run on the development-region data collapsed to a constant
  # score (validation loss 0.0656 at every check from step 100; the model notes in CHANGELOG.md). The shipped
  # models/baselines/ecml-cnn.ecml is older and was trained with it.
  arch_options: {final_relu: false}
  tile_px: 64
  mpp: 1.83
  bev_channels: [occupancy]
  norm_frames: 48
candidates:
  dense_radius_px: 6
  random: 96
  random_min_distance_px: 24
optim:
  # Not the paper's 5e-4: without the final ReLU, the held-out protocol's run at 5e-4 still
  # collapsed to a constant score by step 700; at 1e-4 it kept learning (the model notes in CHANGELOG.md).
  lr: 0.0001
  loss: l1
  batch_frames: 2
  score_chunk: 32
  bf16: true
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
