#include "ecml/sim/simulator.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/sim/geodesy.h"

namespace ecml::sim {
namespace {

double WrapRad(double a) { return std::remainder(a, 2 * kPi); }

}  // namespace

std::uint64_t SubSeed(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::int64_t DriveTimestampNs(std::uint64_t seed, int drive, double time_s) {
  const std::int64_t epoch_s = 1714557600;  // 2024-05-01 10:00:00 UTC
  const std::int64_t offset_s = static_cast<std::int64_t>(seed % 1000ULL) * 86400;  // one day per seed
  const std::int64_t drive_s = static_cast<std::int64_t>(drive) * 3600;
  return (epoch_s + offset_s + drive_s) * 1000000000LL + static_cast<std::int64_t>(std::llround(time_s * 1e9));
}

std::vector<io::OxtsRecord> RouteToOxts(const World& world, const std::vector<RoutePose>& route,
                                        const std::vector<SensorPose>& sensors) {
  ECML_CHECK(route.size() == sensors.size(), "route and sensor poses differ in length");
  const CrsToLatLon geodesy(world.crs_wkt);
  const int n = static_cast<int>(route.size());
  std::vector<io::OxtsRecord> out(route.size());
  auto velocity = [&](int i, double& ve, double& vn, double& vu) {
    const int a = std::max(0, i - 1), b = std::min(n - 1, i + 1);
    const double dt = route[static_cast<std::size_t>(b)].time_s - route[static_cast<std::size_t>(a)].time_s;
    if (dt <= 0) { ve = vn = vu = 0; return; }
    ve = (route[static_cast<std::size_t>(b)].position.easting - route[static_cast<std::size_t>(a)].position.easting) / dt;
    vn = (route[static_cast<std::size_t>(b)].position.northing - route[static_cast<std::size_t>(a)].position.northing) / dt;
    vu = (sensors[static_cast<std::size_t>(b)].up_m - sensors[static_cast<std::size_t>(a)].up_m) / dt;
  };
  for (int i = 0; i < n; ++i) {
    const RoutePose& p = route[static_cast<std::size_t>(i)];
    const SensorPose& s = sensors[static_cast<std::size_t>(i)];
    io::OxtsRecord& r = out[static_cast<std::size_t>(i)];
    const LatLon ll = geodesy.ToLatLon(p.position);
    r.lat = ll.lat;
    r.lon = ll.lon;
    r.alt = s.up_m;
    r.roll = s.roll_rad;
    r.pitch = s.pitch_rad;
    r.yaw = WrapRad(p.heading_rad);
    double ve = 0, vn = 0, vu = 0;
    velocity(i, ve, vn, vu);
    r.ve = ve;
    r.vn = vn;
    const double c = std::cos(p.heading_rad), sn = std::sin(p.heading_rad);
    r.vf = ve * c + vn * sn;
    r.vl = -ve * sn + vn * c;
    r.vu = vu;
    const int a = std::max(0, i - 1), b = std::min(n - 1, i + 1);
    const double dt = route[static_cast<std::size_t>(b)].time_s - route[static_cast<std::size_t>(a)].time_s;
    double yaw_rate = 0, accel = 0;
    if (dt > 0) {
      yaw_rate = WrapRad(route[static_cast<std::size_t>(b)].heading_rad - route[static_cast<std::size_t>(a)].heading_rad) / dt;
      double ve_a, vn_a, vu_a, ve_b, vn_b, vu_b;
      velocity(a, ve_a, vn_a, vu_a);
      velocity(b, ve_b, vn_b, vu_b);
      accel = (std::hypot(ve_b, vn_b) - std::hypot(ve_a, vn_a)) / dt;
    }
    r.af = r.ax = accel;
    r.al = r.ay = r.vf * yaw_rate;
    r.au = r.az = 9.81;
    r.wu = r.wz = yaw_rate;
    r.wf = r.wx = 0;
    r.wl = r.wy = 0;
    r.pos_accuracy = 0.02;
    r.vel_accuracy = 0.02;
    r.navstat = 4;
    r.numsats = 11;
    r.posmode = r.velmode = r.orimode = 6;
  }
  return out;
}

Simulator::Simulator(SimulationOptions options) : options_(options) {
  if (options_.frames < 1) Fail("simulate: --frames must be at least 1, got ", options_.frames);
  if (options_.drives < 1) Fail("simulate: --drives must be at least 1, got ", options_.drives);
  if (!(options_.sensor_height_m > 0)) Fail("simulate: --sensor-height-m must be > 0, got ", options_.sensor_height_m);
  RoutePlanner{options_.route};  // validates the route and sensor options up front
  LidarRaycaster{options_.lidar};
}

std::vector<DriveSummary> Simulator::Run(const World& world, const std::string& out_dir) const {
  const RoutePlanner planner(options_.route);
  const LidarRaycaster lidar(options_.lidar);
  std::vector<DriveSummary> summaries;
  ProgressBar bar("simulate", static_cast<std::size_t>(options_.frames) * static_cast<std::size_t>(options_.drives),
                  "frames", options_.progress);
  for (int d = 0; d < options_.drives; ++d) {
    const std::uint64_t drive_seed = SubSeed(options_.seed, static_cast<std::uint64_t>(d));
    const std::vector<RoutePose> route = planner.Plan(world, options_.frames, drive_seed);
    std::vector<SensorPose> sensors;
    for (const RoutePose& p : route) sensors.push_back(SensorOnGround(world, p.position, p.heading_rad, options_.sensor_height_m));
    const std::vector<io::OxtsRecord> oxts = RouteToOxts(world, route, sensors);

    char name[32];
    std::snprintf(name, sizeof name, "drive_%04d", d);
    DriveSummary summary;
    summary.dir = (std::filesystem::path(out_dir) / name).string();
    io::KittiDriveWriter writer(summary.dir);
    for (std::size_t f = 0; f < route.size(); ++f) {
      const auto t0 = std::chrono::steady_clock::now();
      const PointCloud cloud = lidar.Scan(world, sensors[f], SubSeed(drive_seed, 1000003ULL + f));
      summary.scan_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      summary.points += cloud.size();
      writer.Add(cloud, oxts[f], DriveTimestampNs(options_.seed, d, route[f].time_s));
      ++summary.frames;
      bar.Advance(1, std::string(name) + " " + std::to_string(cloud.size()) + " pts");
    }
    writer.Finish();
    summaries.push_back(summary);
  }
  bar.Finish();
  return summaries;
}

}  // namespace ecml::sim
