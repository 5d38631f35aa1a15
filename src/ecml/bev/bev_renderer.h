#pragma once
/// BevRenderer: a lidar scan -> a d x d birds-eye-view image centred on the vehicle and aligned
/// with the map (+x of the image east, +y south) for a given heading. Rotation is exact: points
/// are rotated, not pixels. Paper Sec. III-A: occupancy of points above the sensor (z > 0).
#include <string>
#include <vector>

#include "ecml/core/defaults.h"
#include "ecml/core/image.h"
#include "ecml/core/point_cloud.h"

namespace ecml::bev {

enum class BevChannel {
  kOccupancy,  ///< 1 where any point above the height threshold falls, else 0 (the paper's)
  kMaxHeight,  ///< highest point above the threshold, metres / height_scale_m, clipped to [0, 1]
  kIntensity,  ///< mean intensity of the points above the threshold, / intensity_scale
  kDensity,    ///< log(1 + count) / log(1 + density_saturation)
};

enum class HeightReference {
  kSensor,       ///< threshold on z in the sensor frame (paper: z > 0)
  kGroundPlane,  ///< threshold on height above a ground plane fitted to the scan
};

/// "occupancy" | "max_height" | "intensity" | "density"; throws ecml::Error for other names.
BevChannel ParseBevChannel(const std::string& name);
std::string BevChannelName(BevChannel channel);
/// "sensor" | "ground"; throws ecml::Error for other names.
HeightReference ParseHeightReference(const std::string& name);

struct BevOptions {
  int size_px = kDefaultTilePx;     ///< d: output is d x d
  double mpp = kDefaultMpp;         ///< metres per BEV pixel (must equal the map's)
  std::vector<BevChannel> channels{BevChannel::kOccupancy};
  HeightReference height_reference = HeightReference::kSensor;
  double min_height_m = 0.0;        ///< keep points strictly above this height
  double max_height_m = 1e9;        ///< and at or below this one
  double height_scale_m = 10.0;     ///< kMaxHeight normaliser
  double intensity_scale = 1.0;     ///< kIntensity normaliser (1 for KITTI, 255 for 8-bit)
  double density_saturation = 16.0; ///< kDensity saturates at this many points per pixel
};

/// Height of the sensor above a ground plane and that plane, fitted to the scan (RANSAC over the
/// lowest points). z_ground(x, y) = a*x + b*y + c in the sensor frame.
struct GroundPlane {
  double a = 0, b = 0, c = -1.73;
  double HeightAbove(double x, double y, double z) const { return z - (a * x + b * y + c); }
};
GroundPlane EstimateGroundPlane(const PointCloud& cloud);

class BevRenderer {
 public:
  explicit BevRenderer(BevOptions options = {});
  const BevOptions& options() const { return options_; }
  int channels() const { return static_cast<int>(options_.channels.size()); }

  /// [C, d, d]. heading_rad: direction of the vehicle's +x, counter-clockwise from east.
  /// Throws ecml::Error when no point passes the height threshold.
  Image Render(const PointCloud& cloud, double heading_rad) const;
  /// The same with the scan's ground plane given (EstimateGroundPlane(cloud)): a query that draws
  /// one scan at many headings fits its plane once. Unused with the sensor reference.
  Image Render(const PointCloud& cloud, double heading_rad, const GroundPlane& plane) const;
  bool uses_ground_plane() const { return options_.height_reference == HeightReference::kGroundPlane; }

 private:
  const BevOptions options_;
};

}  // namespace ecml::bev
