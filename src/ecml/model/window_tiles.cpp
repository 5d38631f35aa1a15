#include "ecml/model/window_tiles.h"

namespace ecml::model {

torch::Tensor CropTiles(const torch::Tensor& window, const torch::Tensor& top_left, int64_t size,
                        int64_t stride) {
  TORCH_CHECK(window.dim() == 3, "CropTiles: window must be [C, H, W], got ", window.sizes());
  TORCH_CHECK(top_left.dim() == 2 && top_left.size(1) == 2, "CropTiles: top_left must be [N, 2], got ",
              top_left.sizes());
  const int64_t n = top_left.size(0);
  if (n == 0) return torch::empty({0, window.size(0), size, size}, window.options());
  auto tl = top_left.to(window.device(), torch::kLong);
  auto x0 = tl.select(1, 0), y0 = tl.select(1, 1);
  const int64_t reach = stride * (size - 1);
  TORCH_CHECK(x0.min().item<int64_t>() >= 0 && y0.min().item<int64_t>() >= 0 &&
                  x0.max().item<int64_t>() + reach < window.size(2) &&
                  y0.max().item<int64_t>() + reach < window.size(1),
              "CropTiles: a tile of ", size, " px (stride ", stride, ") leaves the window ", window.sizes());
  if (!(torch::GradMode::is_enabled() && window.requires_grad())) {
    // Inference: strided views of the window, stacked (row-wise block copies, no index math).
    auto cpu = tl.cpu();
    auto a = cpu.accessor<int64_t, 2>();
    std::vector<torch::Tensor> views;
    views.reserve(static_cast<size_t>(n));
    using torch::indexing::Slice;
    for (int64_t i = 0; i < n; ++i)
      views.push_back(window.index({Slice(), Slice(a[i][1], a[i][1] + reach + 1, stride),
                                    Slice(a[i][0], a[i][0] + reach + 1, stride)}));
    return torch::stack(views);
  }
  // Training: one gather, whose backward is one scatter-add into the window.
  auto steps = torch::arange(size, tl.options()) * stride;
  auto rows = (y0.unsqueeze(1) + steps).view({n, size, 1});  // [N, s, 1]
  auto cols = (x0.unsqueeze(1) + steps).view({n, 1, size});  // [N, 1, s]
  // Advanced indexing on the last two dims: [C, N, s, s] -> [N, C, s, s].
  return window.index({torch::indexing::Slice(), rows, cols}).permute({1, 0, 2, 3});
}

torch::Tensor TopLeftChunk(const torch::Tensor& top_left, int64_t begin, int64_t count,
                           torch::Device device) {
  return top_left.narrow(0, begin, count).to(device, torch::kLong);
}

}  // namespace ecml::model
