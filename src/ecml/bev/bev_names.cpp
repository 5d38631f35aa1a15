#include "ecml/bev/bev_renderer.h"
#include "ecml/core/error.h"

namespace ecml::bev {

BevChannel ParseBevChannel(const std::string& name) {
  if (name == "occupancy") return BevChannel::kOccupancy;
  if (name == "max_height") return BevChannel::kMaxHeight;
  if (name == "intensity") return BevChannel::kIntensity;
  if (name == "density") return BevChannel::kDensity;
  Fail("unknown BEV channel '", name, "' (expected occupancy, max_height, intensity or density)");
}

std::string BevChannelName(BevChannel channel) {
  switch (channel) {
    case BevChannel::kOccupancy: return "occupancy";
    case BevChannel::kMaxHeight: return "max_height";
    case BevChannel::kIntensity: return "intensity";
    case BevChannel::kDensity: return "density";
  }
  return "?";
}

HeightReference ParseHeightReference(const std::string& name) {
  if (name == "sensor") return HeightReference::kSensor;
  if (name == "ground") return HeightReference::kGroundPlane;
  Fail("unknown height reference '", name, "' (expected sensor or ground)");
}

}  // namespace ecml::bev
