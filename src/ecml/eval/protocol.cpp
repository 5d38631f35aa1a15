#include "ecml/eval/protocol.h"

#include <algorithm>
#include <cmath>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/train/validation.h"

namespace ecml::eval {

void ValidateProtocol(const EvalProtocol& p) {
  if (p.waypoints < 1) Fail("`waypoints` ", p.waypoints, ": must be at least 1");
  if (p.tile_px < 8 || p.tile_px % 2) Fail("tile ", p.tile_px, " px: must be even and at least 8");
  if (p.map_px < p.tile_px || p.map_px % 2)
    Fail("`map_px` ", p.map_px, ": must be even and at least the tile (", p.tile_px, " px)");
  if (!(p.heading_noise_deg >= 0 && p.heading_noise_deg <= 180))
    Fail("`heading_noise_deg` ", p.heading_noise_deg, ": must be in [0, 180]");
  if (!(p.mpp > 0)) Fail("resolution ", p.mpp, " m/px: must be positive");
}

train::TrainConfig ProtocolDataConfig(const EvalProtocol& protocol, std::vector<train::DriveSource> sources) {
  train::TrainConfig config;
  config.data.sources = std::move(sources);
  config.data.val_fraction = 0;
  config.model.tile_px = protocol.tile_px;
  config.model.mpp = protocol.mpp;
  return config;
}

std::vector<Waypoint> PlanWaypoints(const train::TrainingData& data, const EvalProtocol& protocol) {
  ValidateProtocol(protocol);
  if (data.train.empty()) Fail("eval: no frame has a whole ", protocol.map_px, "-px map around it");
  const std::size_t total = data.train.size();
  const std::size_t n = std::min<std::size_t>(total, static_cast<std::size_t>(protocol.waypoints));
  std::vector<Waypoint> out;
  for (std::size_t k = 0; k < n; ++k) {
    Waypoint w;
    w.index = static_cast<int>(k);
    w.frame = data.train[k * total / n];
    const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(w.frame.map_index)];
    const train::ProtocolDraw draw = train::DrawProtocolMap(map, w.frame, protocol.tile_px, protocol.map_px,
                                                            protocol.heading_noise_deg, protocol.seed, k);
    w.side_px = draw.side_px;
    w.x0 = draw.x0;
    w.y0 = draw.y0;
    w.truth_deg = RadToDeg(w.frame.yaw_rad);
    w.prior_deg = w.truth_deg + draw.heading_noise_deg;
    w.truth_x_px = w.frame.truth_px.x - w.x0;
    w.truth_y_px = w.frame.truth_px.y - w.y0;
    out.push_back(std::move(w));
  }
  return out;
}

Image WaypointMap(const train::TrainingData& data, const Waypoint& w) {
  const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(w.frame.map_index)];
  return map.Crop(w.x0 + w.side_px / 2, w.y0 + w.side_px / 2, w.side_px);
}

search::PoseGrid WaypointGrid(const Waypoint& w, const EvalProtocol& protocol) {
  search::HeadingRange headings;
  headings.prior_deg = w.prior_deg;
  headings.tolerance_deg = protocol.heading_noise_deg;
  return search::PoseGrid(w.side_px, w.side_px, protocol.tile_px, headings);
}

}  // namespace ecml::eval
