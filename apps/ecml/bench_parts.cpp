#include "bench_parts.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "ecml/core/error.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/model_file.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"

namespace ecml::app {
namespace fs = std::filesystem;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

double GemmTflops(torch::ScalarType dtype) {
  const int64_t n = 2048;
  auto a = torch::randn({n, n}).to(dtype), b = torch::randn({n, n}).to(dtype);
  auto c = torch::mm(a, b);  // warm-up
  const int reps = 6;
  const auto start = Clock::now();
  for (int i = 0; i < reps; ++i) c = torch::mm(a, b);
  return 2.0 * n * n * n * reps / Seconds(start) / 1e12;
}

double PairsPerSecond(model::EnergyNet& net, model::Precision precision, int side) {
  torch::NoGradGuard no_grad;
  const int d = net.tile_px();
  net.set_precision(precision);
  auto lidar = torch::rand({net.lidar_channels(), d, d});
  auto window = torch::rand({3, d + side - 1, d + side - 1});
  auto top_left = torch::empty({side * side, 2}, torch::kInt64);
  for (int i = 0; i < side * side; ++i) top_left[i][0] = i % side, top_left[i][1] = i / side;
  net.ScoreWindow(lidar, window, top_left.narrow(0, 0, std::min(64, side * side)), 256);  // warm-up
  std::vector<double> rates;
  for (int r = 0; r < 3; ++r) {
    const auto start = Clock::now();
    net.ScoreWindow(lidar, window, top_left, 256);
    rates.push_back(side * side / Seconds(start));
  }
  return Median(rates);
}

std::vector<Query> MakeQueries(const BenchArgs& a, double mpp, int tile_px, const fs::path& tmp) {
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> noise(-a.heading_tolerance_deg, a.heading_tolerance_deg);
  std::vector<Query> queries;
  if (!a.map.empty()) {
    geo::MapLoadOptions o;
    o.mpp = mpp;
    const geo::SatelliteMap map = geo::SatelliteMap::Load(a.map, o);
    const PointCloud cloud = io::ReadPointCloud(a.scan);
    for (int q = 0; q < a.queries; ++q) queries.push_back({map, cloud, *a.heading_deg, std::nullopt});
    return queries;
  }
  sim::ProceduralOptions world_options;
  world_options.kind = sim::WorldKind::kTown;
  world_options.seed = a.seed;
  world_options.size_m = (a.map_px + 2 * tile_px) * mpp * 1.6;
  const sim::World world = sim::GenerateProceduralWorld(world_options);
  sim::WriteWorldRasters(world, tmp.string(), "map.tif");
  sim::SimulationOptions sim_options;
  sim_options.frames = a.queries;
  sim_options.seed = a.seed;
  sim_options.route.spacing_m = 40;
  sim_options.route.min_leg_m = 100;
  sim_options.progress = false;
  sim::Simulator(sim_options).Run(world, tmp.string());
  geo::MapLoadOptions o;
  o.mpp = mpp;
  o.progress = false;
  const geo::SatelliteMap full = geo::SatelliteMap::Load((tmp / "map.tif").string(), o);
  const io::KittiDrive drive = io::ReadKittiDrive((tmp / "drive_0000").string());
  const int m = std::min({a.map_px, full.width(), full.height()});
  for (const io::KittiFrame& f : drive.frames) {
    const PixelXY p = full.LatLonToPixel({f.oxts.lat, f.oxts.lon});
    const int px = static_cast<int>(std::lround(p.x)), py = static_cast<int>(std::lround(p.y));
    std::uniform_int_distribution<int> offset(tile_px / 2, m - tile_px / 2);
    const int x0 = std::clamp(px - offset(rng), 0, full.width() - m), y0 = std::clamp(py - offset(rng), 0, full.height() - m);
    Query q{geo::SatelliteMap::FromImage(full.Crop(x0 + m / 2, y0 + m / 2, m), mpp, geo::GeoTransform{}, ""),
            io::ReadPointCloud(f.scan_path), RadToDeg(f.oxts.yaw) + noise(rng), PixelXY{p.x - x0, p.y - y0}};
    queries.push_back(std::move(q));
  }
  return queries;
}

std::shared_ptr<model::EnergyNet> LoadOrCreate(const std::string& path, const std::string& arch) {
  if (!path.empty()) {
    auto net = model::LoadModelFile(path, torch::kCPU);
    net->train(false);
    return net;
  }
  model::ModelSpec spec;
  spec.arch = arch;
  torch::manual_seed(1);
  auto net = model::CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  return net;
}

bool Agree(const search::SearchResult& a, const search::SearchResult& b) {
  return std::abs(a.best.x_px - b.best.x_px) <= 1 && std::abs(a.best.y_px - b.best.y_px) <= 1 &&
         std::abs(WrapDeg(RadToDeg(a.best.heading_rad - b.best.heading_rad))) <= 1.0 + 1e-9;
}

}  // namespace ecml::app
