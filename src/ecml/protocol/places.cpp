#include "ecml/protocol/places.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/core/file_lock.h"
#include "ecml/core/log.h"
#include "ecml/geo/raster_crop.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"
#include "ecml/train/dataset.h"

namespace ecml::protocol {
namespace {

namespace fs = std::filesystem;

const char* const kRasterFiles[] = {"dsm.tif", "dtm.tif", "intensity.tif", "density.tif", "ortho.tif"};

/// The settings a prepared folder must match to be reused.
nlohmann::json Settings(const ProtocolSpec& spec, const Place& p) {
  nlohmann::json j = {{"place", p.name}, {"seed", p.seed}, {"drives", p.drives}, {"frames", p.frames}};
  if (p.kind == PlaceKind::kRasterCrop) {
    j["raster"] = spec.rasters.at(p.raster);
    j["box_m"] = p.box_m;
  } else {
    j["procedural"] = p.world_kind;
  }
  const Sensor& s = spec.sensors.at(p.sensor);
  j["sensor"] = {{"beams", s.beams}, {"azimuth_step_deg", s.azimuth_step_deg}, {"max_elevation_deg", s.max_elevation_deg},
                 {"min_elevation_deg", s.min_elevation_deg}, {"sensor_height_m", s.sensor_height_m},
                 {"spacing_m", s.spacing_m}};
  return j;
}

bool Prepared(const fs::path& dir, const nlohmann::json& settings) {
  std::ifstream in(dir / "place.json");
  if (!in) return false;
  try {
    return nlohmann::json::parse(in) == settings;
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

/// The crop window of `p` in its raster's CRS (west, north, east, south), from the raster's extent.
std::array<double, 4> CropWindow(const ProtocolSpec& spec, const Place& p) {
  const std::string ortho = (fs::path(spec.rasters.at(p.raster)) / "ortho.tif").string();
  const geo::RasterExtent e = geo::ReadRasterExtent(ortho);
  const std::array<double, 4> w{e.west + p.box_m[0], e.north - p.box_m[1], e.west + p.box_m[2], e.north - p.box_m[3]};
  if (w[2] > e.east + 1e-6 || w[3] < e.south - 1e-6)
    Fail(spec.file, ": place ", p.name, ": box_m reaches beyond raster ", spec.rasters.at(p.raster), " (",
         e.east - e.west, " x ", e.north - e.south, " m)");
  return w;
}

sim::World MakeWorld(const ProtocolSpec& spec, const Place& p, const fs::path& dir) {
  if (p.kind == PlaceKind::kProcedural) {
    sim::ProceduralOptions o;
    o.kind = sim::ParseWorldKind(p.world_kind);
    o.seed = p.seed;
    return sim::GenerateProceduralWorld(o);
  }
  const fs::path world_dir = dir.string() + "-world";
  fs::remove_all(world_dir);
  fs::create_directories(world_dir);
  const std::array<double, 4> window = CropWindow(spec, p);
  const fs::path raster(spec.rasters.at(p.raster));
  for (const char* f : kRasterFiles)
    if (fs::exists(raster / f)) geo::CropRaster((raster / f).string(), (world_dir / f).string(), window);
  return sim::LoadRasterWorld(world_dir.string());
}

sim::SimulationOptions SimulationFor(const Sensor& s, const Place& p, bool progress) {
  sim::SimulationOptions o;
  o.frames = p.frames;
  o.drives = p.drives;
  o.seed = p.seed;
  o.sensor_height_m = s.sensor_height_m;
  o.route.spacing_m = s.spacing_m;
  o.lidar.beams = s.beams;
  o.lidar.azimuth_step_deg = s.azimuth_step_deg;
  o.lidar.max_elevation_deg = s.max_elevation_deg;
  o.lidar.min_elevation_deg = s.min_elevation_deg;
  o.progress = progress;
  return o;
}

}  // namespace

std::string PlaceDir(const ProtocolSpec& spec, const std::string& name) {
  const Place& p = spec.place(name);
  if (p.kind == PlaceKind::kRoute) return p.route;
  return (fs::path(spec.data_dir) / name).string();
}

std::vector<train::DriveSource> PreparePlace(const ProtocolSpec& spec, const std::string& name, bool progress) {
  const Place& p = spec.place(name);
  if (p.kind == PlaceKind::kRoute) {
    if (!fs::is_directory(p.route)) Fail(spec.file, ": place ", name, ": route ", p.route, " not found");
    return train::ResolveSources({}, "", {}, {p.route});
  }
  const fs::path dir = PlaceDir(spec, name);
  const nlohmann::json settings = Settings(spec, p);
  fs::create_directories(spec.data_dir);
  const FileLock lock((fs::path(spec.data_dir) / ("." + name + ".lock")).string());  // one preparer at a time
  if (!Prepared(dir, settings)) {
    log::Info("protocol ", spec.name, ": preparing place ", name, " into ", dir.string());
    fs::remove_all(dir);
    fs::create_directories(dir);
    const sim::World world = MakeWorld(spec, p, dir);
    sim::WriteWorldRasters(world, dir.string(), "map.tif");
    sim::Simulator(SimulationFor(spec.sensors.at(p.sensor), p, progress)).Run(world, dir.string());
    WriteFileAtomic((dir / "place.json").string(), settings.dump(2) + "\n");
  }
  return train::ResolveSources({}, "", {dir.string()});
}

double CheckWrittenGap(const ProtocolSpec& spec, const Fold& fold) {
  const Place& test = spec.place(fold.test);
  if (test.kind != PlaceKind::kRasterCrop) return -1;
  auto extent = [&](const std::string& place) {
    const geo::RasterExtent e = geo::ReadRasterExtent(PlaceDir(spec, place) + "-world/ortho.tif");
    return std::array<double, 4>{e.west, -e.north, e.east, -e.south};  // as a box growing south
  };
  double smallest = -1;
  for (const std::string& t : fold.train) {
    const Place& train = spec.place(t);
    if (train.kind != PlaceKind::kRasterCrop || train.raster != test.raster) continue;
    // A training place not prepared yet has no crop to read back: its box, checked on loading.
    const bool written = fs::exists(PlaceDir(spec, t) + "-world/ortho.tif");
    const double gap = written ? BoxGapM(extent(fold.test), extent(t)) : BoxGapM(test.box_m, train.box_m);
    if (gap < spec.min_gap_m)
      Fail(spec.file, ": fold ", fold.name, ": the written crops of ", fold.test, " and ", t, " are ", gap,
           " m apart (min_gap_m is ", spec.min_gap_m, ")");
    smallest = smallest < 0 ? gap : std::min(smallest, gap);
  }
  return smallest;
}

}  // namespace ecml::protocol
