#pragma once
/// Cropping many tiles out of one image window by their top-left pixels (differentiable).
#include <torch/torch.h>

namespace ecml::model {

/// window [C, H, W], top_left [N, 2] (int64 x, y) -> [N, C, size, size] with
/// out[n, c, i, j] = window[c, y_n + stride * i, x_n + stride * j]. Checks the tiles fit.
torch::Tensor CropTiles(const torch::Tensor& window, const torch::Tensor& top_left, int64_t size,
                        int64_t stride = 1);

/// The first `count` rows of `top_left` starting at `begin` as an int64 tensor on `device`.
torch::Tensor TopLeftChunk(const torch::Tensor& top_left, int64_t begin, int64_t count,
                           torch::Device device);

}  // namespace ecml::model
