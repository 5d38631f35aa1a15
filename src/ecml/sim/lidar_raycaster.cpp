#include "ecml/sim/lidar_raycaster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "ecml/core/error.h"

namespace ecml::sim {
namespace {

struct Mat3 {
  double m[3][3];
  void Apply(const double v[3], double out[3]) const {
    for (int r = 0; r < 3; ++r) out[r] = m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2];
  }
};

/// Vehicle (x forward, y left, z up) -> world (east, north, up): Rz(yaw) Ry(pitch) Rx(roll).
Mat3 VehicleToWorld(const SensorPose& pose) {
  const double cr = std::cos(pose.roll_rad), sr = std::sin(pose.roll_rad);
  const double cp = std::cos(pose.pitch_rad), sp = std::sin(pose.pitch_rad);
  const double cy = std::cos(pose.yaw_rad), sy = std::sin(pose.yaw_rad);
  return {{{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
           {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
           {-sp, cp * sr, cp * cr}}};
}

/// Where a ray met the height field: distance along the ray and the cell it hit.
struct Hit {
  double range_m = -1;
  int col = 0, row = 0;
};

/// 2.5D DDA: cells are columns [dtm, dsm]; the ray enters a column through its wall when it is
/// below the top at the entry point, or through the top when it sinks below it inside the cell.
Hit MarchRay(const float* dsm, int w, int h, double u0, double v0, double z0, double du, double dv, double dz,
             double max_range, float local_max) {
  int iu = static_cast<int>(std::floor(u0)), iv = static_cast<int>(std::floor(v0));
  const double inf = std::numeric_limits<double>::infinity();
  const int step_u = du > 0 ? 1 : -1, step_v = dv > 0 ? 1 : -1;
  const double delta_u = du != 0 ? std::abs(1.0 / du) : inf, delta_v = dv != 0 ? std::abs(1.0 / dv) : inf;
  double t_max_u = du > 0 ? (iu + 1 - u0) / du : du < 0 ? (u0 - iu) / -du : inf;
  double t_max_v = dv > 0 ? (iv + 1 - v0) / dv : dv < 0 ? (v0 - iv) / -dv : inf;
  double t_enter = 0;
  bool first = true;
  while (true) {
    const double t_exit = std::min({t_max_u, t_max_v, max_range});
    if (!first) {
      const double top = dsm[static_cast<std::size_t>(iv) * static_cast<std::size_t>(w) + static_cast<std::size_t>(iu)];
      const double z_in = z0 + dz * t_enter;
      if (z_in <= top) return {t_enter, iu, iv};  // wall
      if (dz < 0) {
        const double z_out = z0 + dz * t_exit;
        if (z_out <= top) return {(top - z0) / dz, iu, iv};  // top
      } else if (z_in > local_max) {
        return {};  // rising above everything around
      }
    }
    first = false;
    if (t_exit >= max_range) return {};
    if (t_max_u < t_max_v) {
      iu += step_u;
      t_enter = t_max_u;
      t_max_u += delta_u;
    } else {
      iv += step_v;
      t_enter = t_max_v;
      t_max_v += delta_v;
    }
    if (iu < 0 || iv < 0 || iu >= w || iv >= h) return {};
  }
}

}  // namespace

SensorPose SensorOnGround(const World& world, EastNorth position, double heading_rad, double height_m) {
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  auto ground = [&](double forward, double left) {
    return world.GroundHeight({position.easting + forward * c - left * s, position.northing + forward * s + left * c});
  };
  SensorPose pose;
  pose.position = position;
  pose.up_m = world.GroundHeight(position) + height_m;
  pose.yaw_rad = heading_rad;
  pose.pitch_rad = std::atan2(ground(-1.5, 0) - ground(1.5, 0), 3.0);
  pose.roll_rad = std::atan2(ground(0, 0.8) - ground(0, -0.8), 1.6);
  return pose;
}

LidarRaycaster::LidarRaycaster(LidarOptions options) : options_(options) {
  if (options_.beams < 1) Fail("lidar: beams must be at least 1, got ", options_.beams);
  if (!(options_.azimuth_step_deg > 0.001 && options_.azimuth_step_deg <= 90))
    Fail("lidar: azimuth_step_deg must be in (0.001, 90], got ", options_.azimuth_step_deg);
  if (!(options_.max_range_m > options_.min_range_m && options_.min_range_m >= 0))
    Fail("lidar: need 0 <= min_range_m < max_range_m, got ", options_.min_range_m, " and ", options_.max_range_m);
  if (!(options_.dropout >= 0 && options_.dropout < 1)) Fail("lidar: dropout must be in [0, 1), got ", options_.dropout);
  if (!(options_.range_noise_m >= 0)) Fail("lidar: range_noise_m must be >= 0, got ", options_.range_noise_m);
  if (options_.max_elevation_deg < options_.min_elevation_deg || options_.max_elevation_deg >= 90 ||
      options_.min_elevation_deg <= -90)
    Fail("lidar: beam elevations must satisfy -90 < min <= max < 90 degrees");
}

int LidarRaycaster::RaysPerScan() const {
  return options_.beams * static_cast<int>(std::lround(360.0 / options_.azimuth_step_deg));
}

PointCloud LidarRaycaster::Scan(const World& world, const SensorPose& pose, std::uint64_t seed) const {
  const int w = world.width(), h = world.height();
  const double mpp = world.mpp;
  const PixelXY cell = world.ToCell(pose.position);
  PointCloud cloud;
  cloud.has_intensity = true;
  if (!(cell.x >= 0 && cell.y >= 0 && cell.x < w && cell.y < h)) return cloud;

  // Highest surface within range: rays rising above it can stop.
  const int reach = static_cast<int>(std::ceil(options_.max_range_m / mpp)) + 1;
  const int c0 = std::max(0, static_cast<int>(cell.x) - reach), c1 = std::min(w, static_cast<int>(cell.x) + reach);
  const int r0 = std::max(0, static_cast<int>(cell.y) - reach), r1 = std::min(h, static_cast<int>(cell.y) + reach);
  const float* dsm = world.dsm.plane(0);
  float local_max = -std::numeric_limits<float>::infinity();
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) local_max = std::max(local_max, dsm[world.Index(c, r)]);

  const int azimuths = static_cast<int>(std::lround(360.0 / options_.azimuth_step_deg));
  const int beams = options_.beams;
  std::vector<double> cos_el(beams), sin_el(beams);
  for (int b = 0; b < beams; ++b) {
    const double el = beams == 1 ? options_.max_elevation_deg
                                 : options_.max_elevation_deg - (options_.max_elevation_deg - options_.min_elevation_deg) * b / (beams - 1);
    cos_el[b] = std::cos(DegToRad(el));
    sin_el[b] = std::sin(DegToRad(el));
  }
  const Mat3 rot = VehicleToWorld(pose);
  const float* intensity = world.intensity.empty() ? nullptr : world.intensity.plane(0);
  const float* density = world.density.empty() ? nullptr : world.density.plane(0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  cloud.points.reserve(static_cast<std::size_t>(azimuths) * static_cast<std::size_t>(beams) / 2);

  for (int a = 0; a < azimuths; ++a) {
    const double az = DegToRad(a * 360.0 / azimuths);
    const double ca = std::cos(az), sa = std::sin(az);
    for (int b = 0; b < beams; ++b) {
      const double dir[3] = {cos_el[b] * ca, cos_el[b] * sa, sin_el[b]};
      double world_dir[3];
      rot.Apply(dir, world_dir);
      const Hit hit = MarchRay(dsm, w, h, cell.x, cell.y, pose.up_m, world_dir[0] / mpp, -world_dir[1] / mpp,
                               world_dir[2], options_.max_range_m, local_max);
      if (hit.range_m < options_.min_range_m) continue;
      const std::size_t i = world.Index(hit.col, hit.row);
      if (density && density[i] <= 0) continue;  // water and gaps give no return
      if (options_.dropout > 0 && uniform(rng) < options_.dropout) continue;
      const double range = hit.range_m + options_.range_noise_m * noise(rng);
      if (range <= 0) continue;
      Point p;
      p.x = static_cast<float>(dir[0] * range);
      p.y = static_cast<float>(dir[1] * range);
      p.z = static_cast<float>(dir[2] * range);
      p.intensity = intensity ? intensity[i] : static_cast<float>(options_.default_intensity);
      cloud.points.push_back(p);
    }
  }
  return cloud;
}

}  // namespace ecml::sim
