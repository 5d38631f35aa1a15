#include "ecml/sim/simulator.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <random>

#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/core/progress.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/sim/geodesy.h"

namespace ecml::sim {
namespace {

double WrapRad(double a) { return std::remainder(a, 2 * kPi); }

}  // namespace

FrameSensor DrawFrameSensor(const SensorRandomization& r, const LidarOptions& base, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto uniform = [&rng](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  FrameSensor s;
  s.lidar = base;
  s.lidar.beams = std::uniform_int_distribution<int>(r.min_beams, r.max_beams)(rng);
  s.lidar.max_elevation_deg = uniform(r.min_top_deg, r.max_top_deg);
  s.lidar.min_elevation_deg = uniform(r.min_bottom_deg, r.max_bottom_deg);
  s.lidar.azimuth_step_deg = uniform(r.min_azimuth_step_deg, r.max_azimuth_step_deg);
  s.lidar.range_noise_m = uniform(0.0, r.max_range_noise_m);
  s.lidar.dropout = uniform(0.0, r.max_dropout);
  s.height_m = uniform(r.min_height_m, r.max_height_m);
  const int occluders = std::uniform_int_distribution<int>(0, r.max_occluders)(rng);
  for (int i = 0; i < occluders; ++i)
    s.occluders.push_back({uniform(-kPi, kPi), DegToRad(uniform(r.min_occluder_width_deg, r.max_occluder_width_deg)) / 2,
                           uniform(r.min_occluder_range_m, r.max_occluder_range_m)});
  return s;
}

PointCloud Occlude(const PointCloud& cloud, const std::vector<FrameSensor::Occluder>& occluders) {
  if (occluders.empty()) return cloud;
  PointCloud out = cloud;
  out.points.clear();
  for (const auto& p : cloud.points) {
    const double azimuth = std::atan2(p.y, p.x), range = std::hypot(p.x, p.y);
    bool hidden = false;
    for (const auto& o : occluders)
      if (range > o.range_m && std::abs(WrapRad(azimuth - o.azimuth_rad)) <= o.half_width_rad) hidden = true;
    if (!hidden) out.points.push_back(p);
  }
  return out;
}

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
  if (options_.frames < 1) Fail("simulate: frames must be at least 1, got ", options_.frames);
  if (options_.drives < 1) Fail("simulate: drives must be at least 1, got ", options_.drives);
  if (!(options_.sensor_height_m > 0)) Fail("simulate: sensor_height_m must be > 0, got ", options_.sensor_height_m);
  RoutePlanner{options_.route};  // validates the route and sensor options up front
  LidarRaycaster{options_.lidar};
  const SensorRandomization& r = options_.randomize;
  if (r.enabled) {
    const auto range = [](const char* what, double lo, double hi) {
      if (!(lo <= hi)) Fail("simulate: sensor randomization: ", what, " range ", lo, "..", hi, " is empty");
    };
    range("beams", r.min_beams, r.max_beams);
    range("top beam", r.min_top_deg, r.max_top_deg);
    range("bottom beam", r.min_bottom_deg, r.max_bottom_deg);
    range("azimuth step", r.min_azimuth_step_deg, r.max_azimuth_step_deg);
    range("height", r.min_height_m, r.max_height_m);
    range("occluder width", r.min_occluder_width_deg, r.max_occluder_width_deg);
    range("occluder range", r.min_occluder_range_m, r.max_occluder_range_m);
    if (r.min_beams < 1 || r.min_azimuth_step_deg <= 0 || r.min_height_m <= 0 || r.max_range_noise_m < 0 ||
        r.max_dropout < 0 || r.max_dropout >= 1 || r.max_occluders < 0 || r.max_bottom_deg >= r.min_top_deg)
      Fail("simulate: sensor randomization: beams >= 1, azimuth step > 0, height > 0, noise >= 0, "
           "0 <= dropout < 1, occluders >= 0 and the bottom beam below the top one");
  }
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
    std::vector<FrameSensor> frame_sensors;
    for (std::size_t f = 0; f < route.size(); ++f) {
      FrameSensor fs{options_.lidar, options_.sensor_height_m, {}};
      if (options_.randomize.enabled) fs = DrawFrameSensor(options_.randomize, options_.lidar, SubSeed(drive_seed, 2000003ULL + f));
      sensors.push_back(SensorOnGround(world, route[f].position, route[f].heading_rad, fs.height_m));
      frame_sensors.push_back(std::move(fs));
    }
    const std::vector<io::OxtsRecord> oxts = RouteToOxts(world, route, sensors);

    char name[32];
    std::snprintf(name, sizeof name, "drive_%04d", d);
    DriveSummary summary;
    summary.dir = (std::filesystem::path(out_dir) / name).string();
    io::KittiDriveWriter writer(summary.dir);
    // Each frame's sensor when they are drawn at random, written with the drive (atomically).
    std::ostringstream sensor_log;
    if (options_.randomize.enabled)
      sensor_log << "frame,beams,top_deg,bottom_deg,azimuth_step_deg,height_m,range_noise_m,dropout,occluders\n";
    for (std::size_t f = 0; f < route.size(); ++f) {
      const auto t0 = std::chrono::steady_clock::now();
      const FrameSensor& fs = frame_sensors[f];
      const PointCloud cloud =
          options_.randomize.enabled
              ? Occlude(LidarRaycaster(fs.lidar).Scan(world, sensors[f], SubSeed(drive_seed, 1000003ULL + f)), fs.occluders)
              : lidar.Scan(world, sensors[f], SubSeed(drive_seed, 1000003ULL + f));
      if (options_.randomize.enabled)
        sensor_log << f << "," << fs.lidar.beams << "," << fs.lidar.max_elevation_deg << "," << fs.lidar.min_elevation_deg
                   << "," << fs.lidar.azimuth_step_deg << "," << fs.height_m << "," << fs.lidar.range_noise_m << ","
                   << fs.lidar.dropout << "," << fs.occluders.size() << "\n";
      summary.scan_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      summary.points += cloud.size();
      writer.Add(cloud, oxts[f], DriveTimestampNs(options_.seed, d, route[f].time_s));
      ++summary.frames;
      bar.Advance(1, std::string(name) + " " + std::to_string(cloud.size()) + " pts");
    }
    writer.Finish();
    if (options_.randomize.enabled)
      WriteFileAtomic((std::filesystem::path(summary.dir) / "sensors.csv").string(), sensor_log.str());
    summaries.push_back(summary);
  }
  bar.Finish();
  return summaries;
}

}  // namespace ecml::sim
