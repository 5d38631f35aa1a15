#include "ecml/bev/bev_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ecml/core/error.h"

namespace ecml::bev {
namespace {

/// Height of a point above the configured reference.
struct HeightFn {
  HeightReference reference;
  GroundPlane plane;
  double operator()(const Point& p) const {
    return reference == HeightReference::kSensor ? static_cast<double>(p.z)
                                                 : plane.HeightAbove(p.x, p.y, p.z);
  }
};

/// Per-pixel accumulators for all channels.
struct Cell {
  int count = 0;
  double max_height = -std::numeric_limits<double>::infinity();
  double intensity_sum = 0;
};

void CheckOptions(const BevOptions& o) {
  if (o.size_px <= 0 || o.size_px > 8192) Fail("BEV size must be in 1..8192 px, got ", o.size_px);
  if (!(o.mpp > 0) || !std::isfinite(o.mpp)) Fail("BEV resolution must be > 0 m/px, got ", o.mpp);
  if (o.channels.empty()) Fail("BEV needs at least one channel");
  if (!(o.max_height_m > o.min_height_m))
    Fail("BEV height band is empty: min ", o.min_height_m, " m >= max ", o.max_height_m, " m");
}

}  // namespace

BevRenderer::BevRenderer(BevOptions options) : options_(std::move(options)) { CheckOptions(options_); }

Image BevRenderer::Render(const PointCloud& cloud, double heading_rad) const {
  return Render(cloud, heading_rad, uses_ground_plane() ? EstimateGroundPlane(cloud) : GroundPlane{});
}

Image BevRenderer::Render(const PointCloud& cloud, double heading_rad, const GroundPlane& ground) const {
  const int d = options_.size_px;
  const HeightFn height{options_.height_reference, ground};
  // Vehicle frame (x forward, y left) -> map frame (east, north) for the heading, then to
  // pixels: column = d/2 + east / mpp, row = d/2 - north / mpp (image +y is south).
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  const double inv_mpp = 1.0 / options_.mpp;
  const double half = 0.5 * d;
  std::vector<Cell> cells(static_cast<std::size_t>(d) * static_cast<std::size_t>(d));
  std::size_t kept = 0;
  for (const Point& p : cloud) {
    const double h = height(p);
    if (!(h > options_.min_height_m) || h > options_.max_height_m) continue;
    const double east = c * p.x - s * p.y;
    const double north = s * p.x + c * p.y;
    const double col = std::floor(half + east * inv_mpp);
    const double row = std::floor(half - north * inv_mpp);
    if (col < 0 || row < 0 || col >= d || row >= d) continue;
    Cell& cell = cells[static_cast<std::size_t>(row) * static_cast<std::size_t>(d) + static_cast<std::size_t>(col)];
    ++cell.count;
    cell.max_height = std::max(cell.max_height, h);
    cell.intensity_sum += p.intensity;
    ++kept;
  }
  if (kept == 0)
    Fail("no points above the height threshold (", options_.min_height_m, " m above the ",
         options_.height_reference == HeightReference::kSensor ? "sensor" : "ground plane",
         ") within the ", d * options_.mpp, " m BEV window; the scan has ", cloud.size(), " points");

  Image out(static_cast<int>(options_.channels.size()), d, d);
  const double log_sat = std::log1p(options_.density_saturation);
  for (int ch = 0; ch < out.channels; ++ch) {
    float* plane = out.plane(ch);
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const Cell& cell = cells[i];
      if (cell.count == 0) continue;
      double v = 0;
      switch (options_.channels[static_cast<std::size_t>(ch)]) {
        case BevChannel::kOccupancy: v = 1.0; break;
        case BevChannel::kMaxHeight: v = (cell.max_height - options_.min_height_m) / options_.height_scale_m; break;
        case BevChannel::kIntensity: v = cell.intensity_sum / cell.count / options_.intensity_scale; break;
        case BevChannel::kDensity: v = std::log1p(cell.count) / log_sat; break;
      }
      plane[i] = static_cast<float>(std::clamp(v, 0.0, 1.0));
    }
  }
  return out;
}

}  // namespace ecml::bev
