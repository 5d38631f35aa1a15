#include "ecml/search/pose_grid.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "ecml/core/error.h"

namespace ecml::search {

PoseGrid::PoseGrid(int map_width, int map_height, int tile_px, const HeadingRange& headings,
                   const std::optional<RegionPx>& roi)
    : tile_px_(tile_px), headings_(headings) {
  ECML_CHECK(tile_px > 0, "tile_px ", tile_px);
  // A tile centred on corner c covers pixels c - d/2 .. c - d/2 + d - 1 (SatelliteMap::Crop).
  const int half = tile_px / 2;
  int x0 = half, x1 = map_width - tile_px + half;
  int y0 = half, y1 = map_height - tile_px + half;
  if (x1 < x0 || y1 < y0)
    Fail("map of ", map_width, " x ", map_height, " px is smaller than one ", tile_px, " x ",
         tile_px, " px tile");
  if (roi) {
    x0 = std::max(x0, roi->x0);
    x1 = std::min(x1, roi->x1);
    y0 = std::max(y0, roi->y0);
    y1 = std::min(y1, roi->y1);
    if (x1 < x0 || y1 < y0)
      Fail("region of interest x ", roi->x0, "..", roi->x1, ", y ", roi->y0, "..", roi->y1,
           " px holds no tile centre of the ", map_width, " x ", map_height, " px map (",
           tile_px, " px tiles)");
  }
  x_min_ = x0;
  y_min_ = y0;
  num_x_ = x1 - x0 + 1;
  num_y_ = y1 - y0 + 1;

  if (!std::isfinite(headings.tolerance_deg) || headings.tolerance_deg < 0)
    Fail("heading tolerance ", headings.tolerance_deg, " deg: must be >= 0");
  if (headings.prior_deg && !std::isfinite(*headings.prior_deg))
    Fail("heading prior is not a finite number");
  const double tol = std::floor(headings.tolerance_deg + 1e-9);
  if (!headings.prior_deg || tol >= 180) {
    circular_ = true;
    num_headings_ = 360;
    first_heading_deg_ = headings.prior_deg.value_or(0.0);
    prior_index_ = 0;
  } else {
    const int half_span = static_cast<int>(tol);
    num_headings_ = 2 * half_span + 1;
    first_heading_deg_ = *headings.prior_deg - half_span;
    prior_index_ = half_span;
  }
}

std::size_t PoseGrid::size() const {
  return static_cast<std::size_t>(num_x_) * static_cast<std::size_t>(num_y_) *
         static_cast<std::size_t>(num_headings_);
}

GridPose PoseGrid::Pose(int x_px, int y_px, int heading_index) const {
  return GridPose{x_px, y_px, heading_index, HeadingDeg(heading_index)};
}

bool PoseGrid::ContainsPosition(int x_px, int y_px) const {
  return x_px >= x_min_ && x_px <= x_max() && y_px >= y_min_ && y_px <= y_max();
}

int PoseGrid::WrapHeadingIndex(int heading_index) const {
  if (circular_) return ((heading_index % num_headings_) + num_headings_) % num_headings_;
  return heading_index >= 0 && heading_index < num_headings_ ? heading_index : -1;
}

int PoseGrid::HeadingIndexDistance(int a, int b) const {
  const int d = std::abs(a - b);
  return circular_ ? std::min(d, num_headings_ - d) : d;
}

std::uint64_t PoseGrid::Key(int x_px, int y_px, int heading_index) const {
  const auto ix = static_cast<std::uint64_t>(x_px - x_min_);
  const auto iy = static_cast<std::uint64_t>(y_px - y_min_);
  const auto ih = static_cast<std::uint64_t>(heading_index);
  return (ih * static_cast<std::uint64_t>(num_y_) + iy) * static_cast<std::uint64_t>(num_x_) + ix;
}

GridPose PoseGrid::PoseAt(std::size_t index) const {
  const std::size_t positions = static_cast<std::size_t>(num_x_) * static_cast<std::size_t>(num_y_);
  const auto at = static_cast<int>(index % positions);
  return Pose(x_min_ + at % num_x_, y_min_ + at / num_x_, static_cast<int>(index / positions));
}

void PoseGrid::HeadingPoses(int heading_index, std::vector<GridPose>* poses) const {
  poses->clear();
  for (int y = y_min(); y <= y_max(); ++y)
    for (int x = x_min(); x <= x_max(); ++x) poses->push_back(Pose(x, y, heading_index));
}

}  // namespace ecml::search
