#pragma once
/// RoutePlanner: vehicle routes on a world's drivable ground. Legs between random far-apart
/// goals are found by Dijkstra on a coarse grid whose cost prefers road-like cells and keeps
/// clear of obstacles (off-road worlds: all drivable ground costs alike); the joined path is
/// smoothed, resampled at a fixed spacing, and each pose faces its direction of travel.
#include <cstdint>
#include <vector>

#include "ecml/core/pose.h"
#include "ecml/sim/world.h"

namespace ecml::sim {

struct RouteOptions {
  double spacing_m = 2.0;     ///< distance between consecutive frames
  double speed_mps = 10.0;    ///< vehicle speed (sets the frame times)
  double grid_m = 2.0;        ///< planning grid cell size
  double min_leg_m = 150.0;   ///< goals at least this far (along the path) from the start
  double smoothing_m = 8.0;   ///< moving-average window along the path
  double off_road_cost = 8.0; ///< cost factor of drivable but non-road ground (1 in off-road worlds)
};

/// One frame of a route: position in CRS metres, heading CCW from east, time since the start.
struct RoutePose {
  EastNorth position;
  double heading_rad = 0;
  double time_s = 0;
};

/// How a world's drivable ground falls apart on the planning grid: routes keep to one piece.
struct DrivablePieces {
  double drivable_share = 0;  ///< free planning cells / all planning cells
  int pieces = 0;             ///< connected pieces of free cells
  double largest_m2 = 0;      ///< area of the largest piece
  int route_pieces = 0;       ///< pieces big enough to draw a route's start from
};

class RoutePlanner {
 public:
  explicit RoutePlanner(RouteOptions options = {});
  const RouteOptions& options() const { return options_; }
  /// `frames` poses along one route; deterministic for `seed`. Throws ecml::Error when the
  /// world has too little connected drivable ground.
  std::vector<RoutePose> Plan(const World& world, int frames, std::uint64_t seed) const;
  /// The pieces of drivable ground that Plan() chooses from.
  DrivablePieces Pieces(const World& world) const;

 private:
  const RouteOptions options_;
};

}  // namespace ecml::sim
