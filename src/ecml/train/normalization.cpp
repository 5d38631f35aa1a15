#include "ecml/train/normalization.h"

#include <algorithm>
#include <cmath>

#include "ecml/core/error.h"

namespace ecml::train {

Normalization ComputeNormalization(const TrainingData& data, const TrainConfig& config, int max_frames) {
  ECML_CHECK(!data.train.empty(), "no training frames");
  const bev::BevRenderer renderer(BevOptionsFromConfig(config));
  const int cl = renderer.channels(), d = config.model.tile_px;
  std::vector<double> sum(static_cast<std::size_t>(cl + 3), 0.0), sum_sq(sum.size(), 0.0);
  // The BEV may be larger than the tile (model.bev_px): each channel is averaged over its own pixels.
  double bev_pixels = 0, tile_pixels = 0;
  const std::size_t n = std::min<std::size_t>(data.train.size(), static_cast<std::size_t>(std::max(1, max_frames)));
  for (std::size_t k = 0; k < n; ++k) {
    const TrainFrame& frame = data.train[k * data.train.size() / n];
    Image bev;
    try {
      bev = RenderFrameBev(frame, renderer, 0.0);
    } catch (const Error&) {
      continue;  // no point above the height threshold: training skips the frame too
    }
    const Image tile = data.maps[static_cast<std::size_t>(frame.map_index)]->Crop(frame.cx, frame.cy, d);
    for (int c = 0; c < cl + 3; ++c) {
      const float* p = c < cl ? bev.plane(c) : tile.plane(c - cl);
      const int n_px = c < cl ? bev.width * bev.height : d * d;
      for (int i = 0; i < n_px; ++i) {
        sum[static_cast<std::size_t>(c)] += p[i];
        sum_sq[static_cast<std::size_t>(c)] += static_cast<double>(p[i]) * p[i];
      }
    }
    bev_pixels += bev.width * bev.height;
    tile_pixels += d * d;
  }
  if (tile_pixels == 0) Fail("normalization: none of the ", n, " sampled training frames has a lidar point above the BEV's height threshold");
  Normalization out;
  for (std::size_t c = 0; c < sum.size(); ++c) {
    const double pixels = static_cast<int>(c) < cl ? bev_pixels : tile_pixels;
    const double mean = sum[c] / pixels;
    const double var = std::max(0.0, sum_sq[c] / pixels - mean * mean);
    const double sd = std::sqrt(var);
    out.mean.push_back(static_cast<float>(mean));
    out.stdev.push_back(static_cast<float>(sd > 1e-6 ? sd : 1.0));
  }
  return out;
}

}  // namespace ecml::train
