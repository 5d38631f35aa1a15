#pragma once
/// Training frames: KITTI raw drives on georeferenced satellite maps. The ground truth of each
/// frame is the map pixel of its OXTS lat/lon and its OXTS yaw (GPS is used for training only).
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/image.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/train/train_config.h"

namespace ecml::train {

/// One lidar frame with its ground truth on one of the maps.
struct TrainFrame {
  int map_index = 0;        ///< into TrainingData::maps
  std::string scan_path;    ///< velodyne .bin
  PixelXY truth_px;         ///< continuous map pixel of the vehicle (OXTS lat/lon)
  int cx = 0, cy = 0;       ///< nearest pixel corner: the tile of the truth is centred there
  double yaw_rad = 0;       ///< OXTS yaw (counter-clockwise from east)
};

struct TrainingData {
  std::vector<std::shared_ptr<const geo::SatelliteMap>> maps;
  /// Per map: its above-ground occupancy on the same grid (kOccupancyFile beside the map, read
  /// when optim.geometry_weight > 0), or null.
  std::vector<std::shared_ptr<const geo::SatelliteMap>> occupancy;
  std::vector<TrainFrame> train;
  std::vector<TrainFrame> val;
  int skipped_near_border = 0;  ///< frames dropped because their candidate window left the map
  int skipped_drives = 0;       ///< drives dropped because all their frames were too near the border
};

/// Loads every source (one map per distinct map path). A frame is kept only when the window
/// of side tile_px + 2 * margin_px around its truth lies inside its map. The last val_fraction
/// of each drive (a contiguous block: new places, not neighbours of training frames) is held
/// out. Throws ecml::Error naming the drive or map that cannot be used.
TrainingData LoadTrainingData(const TrainConfig& config, int margin_px);

/// Command-line data -> sources: each of `drives` is DRIVE (on `map`, which must then be given)
/// or DRIVE@MAP; each of `data_dirs` is an `ecml simulate` output folder (its drive_* folders,
/// sorted, on its map.tif); each of `routes` a route in the ECML authors' layout, on its own map.
/// Throws ecml::Error naming the flag and value that cannot be used.
std::vector<DriveSource> ResolveSources(const std::vector<std::string>& drives, const std::string& map,
                                        const std::vector<std::string>& data_dirs,
                                        const std::vector<std::string>& routes = {});

/// The truth of an ECML route's frames on its map (io/ecml_route.h): the authors' pixel label,
/// and the odometry heading turned from the UTM grid to true north (the grid convergence at the
/// GPS position), since the map (Web Mercator) is north-up. Its metres per pixel: the zoom-18
/// tile grid's at the route's latitude times the map's shrink factor.
struct RouteTruth {
  double source_mpp = 0;
  std::vector<PixelXY> source_px;   ///< per frame, on the map image as stored
  std::vector<double> yaw_rad;      ///< per frame, counter-clockwise from true east
};
RouteTruth EcmlRouteTruth(const std::string& route_dir);

/// The BEV options the config describes (channels, height reference, tile, resolution).
bev::BevOptions BevOptionsFromConfig(const TrainConfig& config);

/// Renders the frame's BEV aligned with the map, its centre on the pixel corner (cx, cy):
/// the points are shifted by the sub-pixel offset of the truth and rotated by yaw + noise.
/// [Cl, d, d].
Image RenderFrameBev(const TrainFrame& frame, const bev::BevRenderer& renderer, double heading_noise_rad);

}  // namespace ecml::train
