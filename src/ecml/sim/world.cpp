#include "ecml/sim/world.h"

#include <algorithm>
#include <cmath>

#include "ecml/core/error.h"

namespace ecml::sim {

PixelXY World::ToCell(EastNorth en) const {
  const auto& gt = transform.gt;
  return {(en.easting - gt[0]) / gt[1], (en.northing - gt[3]) / gt[5]};
}

EastNorth World::ToCrs(PixelXY p) const {
  const auto& gt = transform.gt;
  return {gt[0] + p.x * gt[1], gt[3] + p.y * gt[5]};
}

double World::GroundHeight(EastNorth en) const {
  const PixelXY p = ToCell(en);
  const double fx = std::clamp(p.x - 0.5, 0.0, width() - 1.0), fy = std::clamp(p.y - 0.5, 0.0, height() - 1.0);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const int x1 = std::min(x0 + 1, width() - 1), y1 = std::min(y0 + 1, height() - 1);
  const double ax = fx - x0, ay = fy - y0;
  const double top = (1 - ax) * dtm.at(0, y0, x0) + ax * dtm.at(0, y0, x1);
  const double bottom = (1 - ax) * dtm.at(0, y1, x0) + ax * dtm.at(0, y1, x1);
  return (1 - ay) * top + ay * bottom;
}

void World::Validate(const std::string& source) const {
  const int w = width(), h = height();
  if (w < 2 || h < 2) Fail("world ", source, ": the surface model is empty");
  auto same = [&](const Image& im, int c, const char* what) {
    if (im.empty()) return;
    if (im.width != w || im.height != h || im.channels != c)
      Fail("world ", source, ": ", what, " is ", im.channels, "x", im.width, "x", im.height, ", expected ", c, "x", w,
           "x", h, " like the DSM");
  };
  if (rgb.empty()) Fail("world ", source, ": no satellite image");
  same(rgb, 3, "the satellite image");
  same(dtm, 1, "the DTM");
  same(intensity, 1, "the intensity raster");
  same(density, 1, "the density raster");
  if (dtm.empty()) Fail("world ", source, ": no DTM");
  const auto& gt = transform.gt;
  if (gt[2] != 0 || gt[4] != 0 || gt[1] <= 0 || std::abs(gt[5] + gt[1]) > 1e-6 * gt[1])
    Fail("world ", source, ": the grid is not north-up with square cells (geotransform ", gt[1], ", ", gt[2], ", ",
         gt[4], ", ", gt[5], ")");
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (drivable.size() != n || road.size() != n) Fail("world ", source, ": drivable/road masks missing");
}

void ExcludeRegion(World& world, double xmin, double ymin, double xmax, double ymax, double margin_m) {
  const PixelXY a = world.ToCell({xmin - margin_m, ymax + margin_m});
  const PixelXY b = world.ToCell({xmax + margin_m, ymin - margin_m});
  const int c0 = std::max(0, static_cast<int>(std::floor(a.x))), r0 = std::max(0, static_cast<int>(std::floor(a.y)));
  const int c1 = std::min(world.width() - 1, static_cast<int>(std::ceil(b.x)));
  const int r1 = std::min(world.height() - 1, static_cast<int>(std::ceil(b.y)));
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) world.drivable[world.Index(c, r)] = 0;
}

void DeriveDrivable(World& world, const DrivableOptions& options) {
  const int w = world.width(), h = world.height();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  world.drivable.assign(n, 0);
  world.road.assign(n, 0.0f);
  const float* dsm = world.dsm.plane(0);
  const float* dtm = world.dtm.plane(0);
  const double max_step = options.max_slope * world.mpp;
  // Cells without returns: airborne lidar leaves scattered ones everywhere, water leaves whole
  // areas. A cell is taken as water only when most of the window around it has no returns.
  std::vector<int> no_return_sum;  // summed-area table of "no return", (w + 1) x (h + 1)
  const int hw = std::max(0, static_cast<int>(std::lround(options.no_return_window_m / (2 * world.mpp))));
  if (!world.density.empty()) {
    no_return_sum.assign(static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 1), 0);
    const float* density = world.density.plane(0);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        no_return_sum[static_cast<std::size_t>(r + 1) * (w + 1) + (c + 1)] =
            (density[world.Index(c, r)] <= 0 ? 1 : 0) + no_return_sum[static_cast<std::size_t>(r) * (w + 1) + (c + 1)] +
            no_return_sum[static_cast<std::size_t>(r + 1) * (w + 1) + c] - no_return_sum[static_cast<std::size_t>(r) * (w + 1) + c];
  }
  const auto mostly_no_returns = [&](int c, int r) {
    const int c0 = std::max(0, c - hw), c1 = std::min(w, c + hw + 1), r0 = std::max(0, r - hw), r1 = std::min(h, r + hw + 1);
    const auto at = [&](int rr, int cc) { return no_return_sum[static_cast<std::size_t>(rr) * (w + 1) + cc]; };
    const int empty = at(r1, c1) - at(r0, c1) - at(r1, c0) + at(r0, c0);
    return 2 * empty > (c1 - c0) * (r1 - r0);
  };
  for (int r = 1; r + 1 < h; ++r) {
    for (int c = 1; c + 1 < w; ++c) {
      const std::size_t i = world.Index(c, r);
      if (dsm[i] - dtm[i] > options.max_above_ground_m) continue;
      if (!no_return_sum.empty() && world.density.plane(0)[i] <= 0 && mostly_no_returns(c, r)) continue;
      const float red = world.rgb.at(0, r, c), green = world.rgb.at(1, r, c), blue = world.rgb.at(2, r, c);
      if (red + green + blue < 0.02f) continue;  // black: no-data in the image
      const double slope = std::max(std::abs(dtm[i + 1] - dtm[i - 1]), std::abs(dtm[i + w] - dtm[i - w])) / 2.0;
      if (slope > max_step) continue;
      const double rough = std::max({std::abs(dsm[i + 1] - dsm[i]), std::abs(dsm[i - 1] - dsm[i]),
                                     std::abs(dsm[i + w] - dsm[i]), std::abs(dsm[i - w] - dsm[i])});
      if (rough > options.max_roughness_m) continue;
      world.drivable[i] = 1;
      const float chroma = std::max({red, green, blue}) - std::min({red, green, blue});
      const float grey = std::clamp(1.0f - chroma / static_cast<float>(options.max_saturation), 0.0f, 1.0f);
      const float smooth = std::clamp(1.0f - static_cast<float>(rough / options.max_roughness_m), 0.0f, 1.0f);
      const float green_penalty = green > red && green > blue ? 0.5f : 1.0f;  // grass is rarely a road
      world.road[i] = grey * smooth * green_penalty;
    }
  }
}

}  // namespace ecml::sim
