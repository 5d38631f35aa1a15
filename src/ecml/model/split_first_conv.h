#pragma once
/// The split first conv of the pair networks (ECML-CT, ECML-CNN): conv(L ⊕ S) = conv_L(L) +
/// conv_S(S), so that scoring one BEV against many tiles of one window runs the lidar half once,
/// on the tile, and the satellite half once, over the whole window; each tile then samples the
/// window-wide result, and only its 1-px border (which sees the tile's own zero padding) is
/// recomputed. Exact, differentiable.
#include <torch/torch.h>

#include "ecml/model/pair_network.h"

namespace ecml::model {

/// Scores of the tiles of `window_n` at `top_left` [N, 2] (int64 x, y) against `lidar_n`:
/// lidar_n [1, Cl, d, d] and window_n [3, H, W] are normalised network inputs; tiles are d x d;
/// the rest of the network runs on chunks of `batch` tiles. -> [N], as
/// net.forward(crop(lidar_n ⊕ window_n)) would give. The first conv needs a symmetric stride and
/// padding, no dilation, no groups.
torch::Tensor SplitFirstConvScores(PairNetwork& net, const torch::Tensor& lidar_n, const torch::Tensor& window_n,
                                   const torch::Tensor& top_left, int batch);

}  // namespace ecml::model
