#include "ecml/model/split_first_conv.h"

#include <algorithm>
#include <vector>

#include "ecml/model/window_tiles.h"

namespace ecml::model {

namespace F = torch::nn::functional;

// For a conv of kernel k, stride s, zero padding p on a d x d tile with
// Ho = (d + 2p - k) / s + 1 outputs per side, output (i, j) of the tile at (x0, y0) reads tile
// pixels s*i - p ... s*i - p + k - 1. Where they all lie inside the tile ("interior") it equals
// output (y0 + s*i, x0 + s*j) of the stride-1 conv over the whole window; the first `lo` and last
// `hi` rows/cols touch the tile's zero padding and are recomputed from the padded tile itself.
namespace {

struct Border {
  int64_t out, lo, hi;  // outputs per side; border outputs at the start and at the end
};

Border BorderOf(int64_t d, int64_t k, int64_t s, int64_t p) {
  Border b;
  b.out = (d + 2 * p - k) / s + 1;
  b.lo = (p + s - 1) / s;                  // s*i - p < 0
  const int64_t last_interior = (d + p - k) / s;  // s*i - p + k - 1 <= d - 1
  b.hi = std::max<int64_t>(0, b.out - 1 - last_interior);
  if (b.lo + b.hi > b.out) b.lo = b.out, b.hi = 0;
  return b;
}

/// The sat half of the first conv for each tile: [N, Co, Ho, Ho].
torch::Tensor SatHalfPerTile(const torch::Tensor& window_conv, const torch::Tensor& window,
                             const torch::Tensor& top_left, const torch::Tensor& weight, int64_t d,
                             int64_t s, int64_t p) {
  const int64_t k = weight.size(2);
  const Border b = BorderOf(d, k, s, p);
  const int64_t inner = b.out - b.lo - b.hi;
  // Interior: gathered from the window-wide conv.
  torch::Tensor interior;
  if (inner > 0) {
    auto tl = top_left + s * b.lo;  // first interior output sits at window pixel y0 + s*lo
    interior = CropTiles(window_conv, tl, inner, s);  // [N, Co, inner, inner]
  }
  if (b.lo == 0 && b.hi == 0) return interior;
  // Border: the zero-padded tiles, convolved only where needed.
  auto tiles = F::pad(CropTiles(window, top_left, d), F::PadFuncOptions({p, p, p, p}));
  auto conv = [&](const torch::Tensor& x) { return F::conv2d(x, weight, F::Conv2dFuncOptions().stride(s)); };
  auto rows = [&](int64_t first, int64_t count) {  // output rows [first, first+count), all cols
    return conv(tiles.narrow(2, s * first, s * (count - 1) + k));
  };
  auto cols = [&](int64_t first, int64_t count, int64_t row0, int64_t nrows) {
    return conv(tiles.narrow(3, s * first, s * (count - 1) + k).narrow(2, s * row0, s * (nrows - 1) + k));
  };
  std::vector<torch::Tensor> bands;
  if (b.lo > 0) bands.push_back(rows(0, b.lo));
  if (inner > 0) {
    std::vector<torch::Tensor> middle;
    if (b.lo > 0) middle.push_back(cols(0, b.lo, b.lo, inner));
    middle.push_back(interior);
    if (b.hi > 0) middle.push_back(cols(b.out - b.hi, b.hi, b.lo, inner));
    bands.push_back(torch::cat(middle, 3));
  }
  if (b.hi > 0) bands.push_back(rows(b.out - b.hi, b.hi));
  return torch::cat(bands, 2);
}

}  // namespace

torch::Tensor SplitFirstConvScores(PairNetwork& net, const torch::Tensor& lidar_n, const torch::Tensor& window_n,
                                   const torch::Tensor& top_left, int batch) {
  TORCH_CHECK(lidar_n.dim() == 4 && lidar_n.size(0) == 1 && lidar_n.size(2) == lidar_n.size(3) && window_n.dim() == 3 &&
                  window_n.size(0) == 3 && batch > 0,
              "SplitFirstConvScores: lidar [1, Cl, d, d], window [3, H, W] and batch > 0 expected, got ",
              lidar_n.sizes(), " and ", window_n.sizes());
  const int64_t n = top_left.size(0), d = lidar_n.size(2), cl = lidar_n.size(1);
  auto& conv = net.first_conv();
  const auto& copts = conv->options;
  const int64_t s = (*copts.stride())[0];
  const auto* pad = c10::get_if<torch::ExpandingArray<2>>(&copts.padding());
  TORCH_CHECK(pad && (*copts.stride())[1] == s && (**pad)[0] == (**pad)[1] &&
                  (*copts.dilation())[0] == 1 && copts.groups() == 1,
              "ScoreWindow: the split first conv needs symmetric stride and padding");
  TORCH_CHECK(conv->weight.size(1) == cl + 3, "SplitFirstConvScores: the first conv takes ", conv->weight.size(1),
              " channels, not ", cl, " lidar + 3");
  const int64_t p = (**pad)[0];
  auto w_lidar = conv->weight.narrow(1, 0, cl), w_sat = conv->weight.narrow(1, cl, 3);
  auto bias = conv->options.bias() ? conv->bias : torch::Tensor();
  // Lidar half: once, on the tile with the tile's own padding (bias added here, once).
  auto lidar_half = F::conv2d(lidar_n, w_lidar, F::Conv2dFuncOptions().bias(bias).stride(s).padding(p));
  // Sat half: once over the whole window at stride 1; each tile samples it at stride s.
  auto window_conv = F::conv2d(window_n.unsqueeze(0), w_sat, F::Conv2dFuncOptions().padding(p))[0];
  std::vector<torch::Tensor> scores;
  for (int64_t begin = 0; begin < n; begin += batch) {
    const int64_t count = std::min<int64_t>(batch, n - begin);
    auto tl = TopLeftChunk(top_left, begin, count, window_n.device());
    auto sat_half = SatHalfPerTile(window_conv, window_n, tl, w_sat, d, s, p);
    scores.push_back(net.forward_from_first_conv(lidar_half + sat_half));
  }
  if (scores.empty()) return torch::empty({0}, window_n.options());
  return torch::cat(scores);
}

}  // namespace ecml::model
