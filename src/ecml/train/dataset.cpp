#include "ecml/train/dataset.h"

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <map>

#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/geo/web_mercator.h"
#include "ecml/io/ecml_route.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::train {
namespace {

/// Every frame of `source` with its truth on `map` (before the border check).
std::vector<TrainFrame> SourceFrames(const DriveSource& source, const geo::SatelliteMap& map, int map_index,
                                     int stride) {
  std::vector<TrainFrame> frames;
  auto add = [&](const std::string& scan, PixelXY truth, double yaw_rad) {
    TrainFrame frame;
    frame.map_index = map_index;
    frame.scan_path = scan;
    frame.truth_px = truth;
    frame.cx = static_cast<int>(std::lround(truth.x));
    frame.cy = static_cast<int>(std::lround(truth.y));
    frame.yaw_rad = yaw_rad;
    frames.push_back(std::move(frame));
  };
  const auto step = static_cast<std::size_t>(stride);
  if (io::IsEcmlRoute(source.drive)) {
    const io::EcmlRoute route = io::ReadEcmlRoute(source.drive);
    const RouteTruth truth = EcmlRouteTruth(source.drive);
    for (std::size_t i = 0; i < route.frames.size(); i += step)
      add(route.frames[i].scan_path, map.SourceToPixel(truth.source_px[i]), truth.yaw_rad[i]);
    return frames;
  }
  const io::KittiDrive drive = io::ReadKittiDrive(source.drive);
  for (std::size_t i = 0; i < drive.frames.size(); i += step) {
    const auto& f = drive.frames[i];
    add(f.scan_path, map.LatLonToPixel({f.oxts.lat, f.oxts.lon}), f.oxts.yaw);
  }
  return frames;
}

/// The occupancy raster beside `map_path` on the map's own working grid (the same file grid, the
/// same warp), or null when there is none.
std::shared_ptr<const geo::SatelliteMap> LoadOccupancy(const std::string& map_path, geo::MapLoadOptions options) {
  const auto path = std::filesystem::path(map_path).parent_path() / kOccupancyFile;
  if (!std::filesystem::exists(path)) {
    log::Warn("map ", map_path, ": no ", kOccupancyFile, " beside it: its frames train without the geometry loss");
    return nullptr;
  }
  options.progress = false;
  return std::make_shared<geo::SatelliteMap>(geo::SatelliteMap::Load(path.string(), options));
}

}  // namespace

RouteTruth EcmlRouteTruth(const std::string& route_dir) {
  const io::EcmlRoute route = io::ReadEcmlRoute(route_dir);
  RouteTruth truth;
  const double shrink = route.map_shrink;
  truth.source_mpp = shrink * geo::GroundMetresPerPixel(route.map_zoom, route.frames.front().lat);
  for (const auto& f : route.frames) {
    truth.source_px.push_back({f.label_x / shrink, f.label_y / shrink});
    // UTM grid convergence: grid north lies gamma east of true north (gamma < 0 west of the
    // zone's central meridian), so a grid heading is a true heading plus gamma.
    const double zone = std::floor((f.lon + 180.0) / 6.0) + 1.0;
    const double central_deg = 6.0 * zone - 183.0;
    const double gamma = std::atan(std::tan(DegToRad(f.lon - central_deg)) * std::sin(DegToRad(f.lat)));
    truth.yaw_rad.push_back(f.heading_grid_rad - gamma);
  }
  return truth;
}

std::vector<DriveSource> ResolveSources(const std::vector<std::string>& drives, const std::string& map,
                                        const std::vector<std::string>& data_dirs,
                                        const std::vector<std::string>& routes) {
  namespace fs = std::filesystem;
  std::vector<DriveSource> out;
  for (const auto& d : drives) {
    const auto at = d.rfind('@');
    if (at != std::string::npos) {
      out.push_back({d.substr(0, at), d.substr(at + 1)});
    } else {
      if (map.empty()) Fail("`drive` ", d, ": no map for it (give `map` MAP, or the drive as DRIVE@MAP)");
      out.push_back({d, map});
    }
  }
  for (const auto& dir : data_dirs) {
    const fs::path map_file = fs::path(dir) / "map.tif";
    if (!fs::exists(map_file)) Fail("`data` ", dir, ": no map.tif in it (is it an `ecml simulate` output folder?)");
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_directory() && e.path().filename().string().rfind("drive_", 0) == 0) found.push_back(e.path().string());
    if (found.empty()) Fail("`data` ", dir, ": no drive_* folders in it");
    std::sort(found.begin(), found.end());
    for (const auto& d : found) out.push_back({d, map_file.string()});
  }
  for (const auto& r : routes) {
    if (!io::IsEcmlRoute(r)) Fail("`route` ", r, ": not a route in the ECML authors' layout (lidar_data/, sat_images/pixel_gps.txt)");
    out.push_back({r, io::ReadEcmlRoute(r).map_path});
  }
  return out;
}

bev::BevOptions BevOptionsFromConfig(const TrainConfig& config) { return model::BevOptionsFor(SpecFromConfig(config)); }

TrainingData LoadTrainingData(const TrainConfig& config, int margin_px) {
  if (config.data.sources.empty()) Fail("train: no training drives given (`data.sources`)");
  TrainingData data;
  std::map<std::string, int> map_index;
  const int window = config.model.tile_px + 2 * margin_px;
  for (const auto& source : config.data.sources) {
    auto found = map_index.find(source.map);
    const bool route = io::IsEcmlRoute(source.drive);
    if (found == map_index.end()) {
      geo::MapLoadOptions options;
      options.mpp = config.model.mpp;
      if (route) options.source_mpp = EcmlRouteTruth(source.drive).source_mpp;
      auto map = std::make_shared<geo::SatelliteMap>(geo::SatelliteMap::Load(source.map, options));
      if (!route && !map->georeferenced())
        Fail("map ", source.map, ": not georeferenced; training needs the OXTS lat/lon of each frame on it");
      found = map_index.emplace(source.map, static_cast<int>(data.maps.size())).first;
      data.maps.push_back(std::move(map));
      data.occupancy.push_back(config.optim.geometry_weight > 0 ? LoadOccupancy(source.map, options) : nullptr);
    }
    const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(found->second)];
    const std::vector<TrainFrame> all = SourceFrames(source, map, found->second, config.data.frame_stride);
    std::vector<TrainFrame> frames;
    int inside_map = 0;  // frames on the map, margin or not
    for (const TrainFrame& frame : all) {
      if (!map.TileFits(frame.cx, frame.cy, window)) {
        ++data.skipped_near_border;
        inside_map += map.TileFits(frame.cx, frame.cy, 2);
        continue;
      }
      frames.push_back(frame);
    }
    if (frames.empty()) {
      // No frame inside the map at all: the wrong map. Frames inside it but all too near its
      // border: this drive cannot be used with this margin, the others may.
      if (inside_map == 0)
        Fail("drive ", source.drive, ": no frame lies inside map ", source.map, " (is it the right map?)");
      ++data.skipped_drives;
      log::Warn("drive ", source.drive, ": all ", all.size(), " frames are within ", margin_px,
                " px of the border of map ", source.map, "; skipped");
      continue;
    }
    // The held-out block is the end of the drive: places the training frames did not see.
    const std::size_t n_val = static_cast<std::size_t>(std::floor(config.data.val_fraction * static_cast<double>(frames.size())));
    const std::size_t n_train = frames.size() - n_val;
    data.train.insert(data.train.end(), frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(n_train));
    data.val.insert(data.val.end(), frames.begin() + static_cast<std::ptrdiff_t>(n_train), frames.end());
  }
  if (data.train.empty() && data.skipped_drives == static_cast<int>(config.data.sources.size()))
    Fail("train: every drive's frames lie within ", margin_px, " px of their map's border (a smaller `validation.map_px` needs less)");
  if (data.train.empty()) Fail("train: no training frames left after holding out validation frames");
  // Spread the validation frames over all sources when they must be thinned.
  if (config.data.max_val_frames >= 0 && data.val.size() > static_cast<std::size_t>(config.data.max_val_frames)) {
    std::vector<TrainFrame> thinned;
    const double step = static_cast<double>(data.val.size()) / std::max(1, config.data.max_val_frames);
    for (int i = 0; i < config.data.max_val_frames; ++i)
      thinned.push_back(data.val[static_cast<std::size_t>(std::floor(i * step))]);
    data.val = std::move(thinned);
  }
  return data;
}

Image RenderFrameBev(const TrainFrame& frame, const bev::BevRenderer& renderer, double heading_noise_rad) {
  PointCloud cloud = io::ReadPointCloud(frame.scan_path);
  const double heading = frame.yaw_rad + heading_noise_rad;
  const double mpp = renderer.options().mpp;
  // Map-frame offset of the vehicle from the pixel corner the BEV is centred on, expressed in
  // the frame the renderer rotates from (so it lands exactly east/south after rotation).
  const double de = (frame.truth_px.x - frame.cx) * mpp;
  const double dn = -(frame.truth_px.y - frame.cy) * mpp;
  const double c = std::cos(heading), s = std::sin(heading);
  const auto dx = static_cast<float>(c * de + s * dn);
  const auto dy = static_cast<float>(-s * de + c * dn);
  for (auto& p : cloud.points) {
    p.x += dx;
    p.y += dy;
  }
  return renderer.Render(cloud, heading);
}

}  // namespace ecml::train
