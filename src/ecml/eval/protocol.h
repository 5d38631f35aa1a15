#pragma once
/// The paper's evaluation protocol (Sec. IV): waypoints spread evenly over the test drives; for
/// each, a map_px x map_px map cropped from its satellite map with the vehicle at a uniformly
/// random offset (its tile inside), and a heading prior = truth + U[-noise, +noise]. The plan is
/// a pure function of the data and the seed, so every method sees the same maps and priors.
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/core/defaults.h"
#include "ecml/core/image.h"
#include "ecml/search/pose_grid.h"
#include "ecml/train/dataset.h"

namespace ecml::eval {

struct EvalProtocol {
  int waypoints = 100;            ///< frames evaluated, evenly spaced over all drives' frames
  int map_px = 192;               ///< side of the cropped search map (351 m at 1.83 m/px)
  double heading_noise_deg = 10;  ///< compass prior error, uniform in +-this; searched +-this at 1 deg
  std::uint64_t seed = 1;         ///< crops and priors
  int tile_px = kDefaultTilePx;   ///< the tile (and BEV) side all methods use
  double mpp = kDefaultMpp;       ///< metres per pixel
};

/// One query of the protocol.
struct Waypoint {
  int index = 0;             ///< 0..n-1, in drive order
  train::TrainFrame frame;   ///< the scan and its ground truth on the full map
  int x0 = 0, y0 = 0;        ///< top-left of the cropped map on the full map
  int side_px = 0;           ///< the cropped map's side
  double prior_deg = 0;      ///< heading prior (degrees, counter-clockwise from east)
  double truth_deg = 0;      ///< true heading
  double truth_x_px = 0;     ///< the true position on the cropped map (continuous pixel)
  double truth_y_px = 0;
};

/// The protocol's waypoints over `data.train` (all frames that fit a whole map). Throws
/// ecml::Error when no frame fits or the protocol is invalid.
std::vector<Waypoint> PlanWaypoints(const train::TrainingData& data, const EvalProtocol& protocol);

/// The waypoint's cropped map, RGB in [0, 1] (3 x side x side).
Image WaypointMap(const train::TrainingData& data, const Waypoint& waypoint);

/// The candidate poses of the waypoint: every tile centre of the cropped map, headings of the
/// prior +- noise at 1 deg.
search::PoseGrid WaypointGrid(const Waypoint& waypoint, const EvalProtocol& protocol);

/// Throws ecml::Error naming the field when `protocol` is invalid.
void ValidateProtocol(const EvalProtocol& protocol);

/// The training-data config that loads the protocol's frames: tile, resolution and a margin
/// that keeps a whole map around every frame; every frame is a test frame (no val split).
train::TrainConfig ProtocolDataConfig(const EvalProtocol& protocol, std::vector<train::DriveSource> sources);

}  // namespace ecml::eval
