#pragma once
/// PoseGrid: the candidate poses of the search (paper Sec. III-D). Positions are the pixel
/// corners (cx, cy) of the map where the d x d tile centred there fits (optionally inside a
/// region of interest); headings are whole degrees: prior +- tolerance, or the full circle.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace ecml::search {

/// A box of pixel corners on the map grid, both ends included: x0 <= cx <= x1, y0 <= cy <= y1.
struct RegionPx {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// The headings searched, degrees counter-clockwise from east, at 1 degree steps.
struct HeadingRange {
  std::optional<double> prior_deg;  ///< none: the full circle 0, 1, ..., 359
  double tolerance_deg = 10.0;      ///< prior +- floor(tolerance); >= 180: full circle from prior
};

/// One candidate pose: the tile centre (a pixel corner) and the heading.
struct GridPose {
  int x_px = 0;
  int y_px = 0;
  int heading_index = 0;   ///< index into the grid's headings
  double heading_deg = 0;  ///< PoseGrid::HeadingDeg(heading_index)
};

class PoseGrid {
 public:
  /// All centres where a tile_px tile fits in a map_width x map_height map, clipped to `roi`.
  /// Throws ecml::Error when no tile fits (map smaller than one tile, roi outside the map).
  PoseGrid(int map_width, int map_height, int tile_px, const HeadingRange& headings,
           const std::optional<RegionPx>& roi = std::nullopt);

  int x_min() const { return x_min_; }
  int x_max() const { return x_min_ + num_x_ - 1; }
  int y_min() const { return y_min_; }
  int y_max() const { return y_min_ + num_y_ - 1; }
  int num_x() const { return num_x_; }
  int num_y() const { return num_y_; }
  int num_headings() const { return num_headings_; }
  int tile_px() const { return tile_px_; }
  /// Headings wrap around (the full circle is searched).
  bool circular() const { return circular_; }
  /// The heading range the grid was made from (a window of the grid takes the same headings).
  const HeadingRange& headings() const { return headings_; }
  /// The index of the prior heading (0 without a prior).
  int prior_index() const { return prior_index_; }
  std::size_t size() const;

  double HeadingDeg(int heading_index) const { return first_heading_deg_ + heading_index; }
  GridPose Pose(int x_px, int y_px, int heading_index) const;
  bool ContainsPosition(int x_px, int y_px) const;
  /// `heading_index` wrapped onto the grid when circular; -1 when outside a non-circular grid.
  int WrapHeadingIndex(int heading_index) const;
  /// Heading-index distance, around the circle when circular.
  int HeadingIndexDistance(int a, int b) const;
  /// A unique key of a pose of this grid (for de-duplication): its index in heading, row, column
  /// order, 0 .. size() - 1.
  std::uint64_t Key(int x_px, int y_px, int heading_index) const;
  /// The pose whose Key is `index`.
  GridPose PoseAt(std::size_t index) const;
  /// Every position at heading `heading_index`, row by row, in *poses (cleared first).
  void HeadingPoses(int heading_index, std::vector<GridPose>* poses) const;

 private:
  int x_min_ = 0, y_min_ = 0, num_x_ = 0, num_y_ = 0;
  int num_headings_ = 0, prior_index_ = 0, tile_px_ = 0;
  double first_heading_deg_ = 0;
  bool circular_ = false;
  HeadingRange headings_;
};

}  // namespace ecml::search
