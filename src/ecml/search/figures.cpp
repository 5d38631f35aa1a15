#include "ecml/search/figures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

using Rgb = std::array<float, 3>;

/// A dark-purple -> orange -> yellow ramp, t in [0, 1].
Rgb Ramp(float t) {
  static const std::array<Rgb, 4> stops{{{0.05f, 0.03f, 0.20f}, {0.55f, 0.10f, 0.50f},
                                          {0.95f, 0.45f, 0.10f}, {1.00f, 1.00f, 0.35f}}};
  t = std::clamp(t, 0.0f, 1.0f) * 3.0f;
  const int i = std::min(2, static_cast<int>(t));
  const float f = t - static_cast<float>(i);
  Rgb c;
  for (int k = 0; k < 3; ++k)
    c[static_cast<std::size_t>(k)] = stops[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] * (1 - f) +
                                     stops[static_cast<std::size_t>(i) + 1][static_cast<std::size_t>(k)] * f;
  return c;
}

void SetPixel(Image* img, int x, int y, const Rgb& c, float alpha = 1.0f) {
  if (x < 0 || y < 0 || x >= img->width || y >= img->height) return;
  for (int k = 0; k < 3; ++k)
    img->at(k, y, x) = (1 - alpha) * img->at(k, y, x) + alpha * c[static_cast<std::size_t>(k)];
}

/// A 2-px outline of the d x d box with top-left pixel (x0, y0).
void DrawBox(Image* img, int x0, int y0, int d, const Rgb& c) {
  for (int t = 0; t < 2; ++t)
    for (int i = 0; i < d; ++i) {
      SetPixel(img, x0 + i, y0 + t, c);
      SetPixel(img, x0 + i, y0 + d - 1 - t, c);
      SetPixel(img, x0 + t, y0 + i, c);
      SetPixel(img, x0 + d - 1 - t, y0 + i, c);
    }
}

Image RgbOf(const Image& map_rgb) {
  ECML_CHECK(map_rgb.channels == 3, "map must be RGB, got ", map_rgb.channels, " channels");
  return map_rgb;
}

}  // namespace

Image MinEnergyOverHeading(const SearchResult& result, int map_width, int map_height) {
  Image out(1, map_height, map_width, std::numeric_limits<float>::quiet_NaN());
  for (const ScoredPose& s : result.scored) {
    if (s.x_px < 0 || s.y_px < 0 || s.x_px >= map_width || s.y_px >= map_height) continue;
    float& v = out.at(0, s.y_px, s.x_px);
    if (std::isnan(v) || s.energy < v) v = s.energy;
  }
  return out;
}

Image EnergyHeatmap(const SearchResult& result, const Image& map_rgb, int fill_radius_px) {
  Image out = RgbOf(map_rgb);
  const Image e = MinEnergyOverHeading(result, map_rgb.width, map_rgb.height);
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float v : e.data)
    if (!std::isnan(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  const float span = hi > lo ? hi - lo : 1.0f;
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      // The nearest scored position within the fill radius (two-stage gaps, tile borders).
      float v = e.at(0, y, x);
      for (int r = 1; std::isnan(v) && r <= fill_radius_px; ++r)
        for (int dy = -r; dy <= r && std::isnan(v); ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= out.width || yy >= out.height) continue;
            if (!std::isnan(e.at(0, yy, xx))) {
              v = e.at(0, yy, xx);
              break;
            }
          }
      const float grey = (map_rgb.at(0, y, x) + map_rgb.at(1, y, x) + map_rgb.at(2, y, x)) / 3.0f;
      if (std::isnan(v)) {
        for (int k = 0; k < 3; ++k) out.at(k, y, x) = 0.4f * map_rgb.at(k, y, x);
        continue;
      }
      const Rgb c = Ramp((hi - v) / span);
      for (int k = 0; k < 3; ++k) out.at(k, y, x) = 0.25f * grey + 0.75f * c[static_cast<std::size_t>(k)];
    }
  return out;
}

std::array<float, 3> EnergyColour(float t) { return Ramp(t); }

void MarkPose(Image* img, const MapPose& pose, const std::array<float, 3>& colour) {
  const int x = static_cast<int>(std::lround(pose.x_px)), y = static_cast<int>(std::lround(pose.y_px));
  for (int i = -4; i <= 4; ++i) {
    SetPixel(img, x + i, y, colour);
    SetPixel(img, x, y + i, colour);
  }
  for (int i = 5; i <= 10; ++i)  // image y grows south
    SetPixel(img, x + static_cast<int>(std::lround(i * std::cos(pose.heading_rad))),
             y - static_cast<int>(std::lround(i * std::sin(pose.heading_rad))), colour);
}

Image PoseOverlay(const Image& map_rgb, const Image& bev, const MapPose& estimate,
                  const std::optional<PixelXY>& truth) {
  Image out = RgbOf(map_rgb);
  ECML_CHECK(bev.channels >= 1 && bev.width == bev.height, "BEV must be C x d x d");
  const int d = bev.width, half = d / 2;
  const int ex = static_cast<int>(std::lround(estimate.x_px)), ey = static_cast<int>(std::lround(estimate.y_px));
  const Rgb red{1.0f, 0.1f, 0.1f}, green{0.1f, 1.0f, 0.2f};
  for (int y = 0; y < d; ++y)
    for (int x = 0; x < d; ++x)
      if (bev.at(0, y, x) > 0) SetPixel(&out, ex - half + x, ey - half + y, red, 0.8f);
  if (truth)
    DrawBox(&out, static_cast<int>(std::lround(truth->x)) - half,
            static_cast<int>(std::lround(truth->y)) - half, d, green);
  DrawBox(&out, ex - half, ey - half, d, red);
  // Heading tick from the vehicle (image y grows south).
  for (int i = 0; i <= half; ++i)
    SetPixel(&out, ex + static_cast<int>(std::lround(i * std::cos(estimate.heading_rad))),
             ey - static_cast<int>(std::lround(i * std::sin(estimate.heading_rad))), Rgb{1, 1, 0});
  return out;
}

}  // namespace ecml::search
