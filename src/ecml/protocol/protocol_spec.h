#pragma once
/// An evaluation protocol as data (configs/protocols/*.yaml): the places it prepares (crops of
/// real rasters, procedural worlds, real routes), the sensors that scan them, and the folds that
/// pair one test place with the places its models may train on. LoadProtocol checks what makes a
/// protocol honest before anything runs: every training crop of a test place's raster lies at
/// least `min_gap_m` from it, no fold trains on its test place, a procedural test place held out
/// by kind has no training place of that kind, and one held out by seed shares no seed with one.
/// A fold's adaptation places may cover its test area, but never with the test's drives.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ecml/eval/protocol.h"

namespace ecml::protocol {

/// A sensor of the protocol (sim::LidarOptions' fields and the mount), and the frame spacing.
struct Sensor {
  int beams = 64;
  double azimuth_step_deg = 0.17;
  double max_elevation_deg = 2.0, min_elevation_deg = -24.8;
  double sensor_height_m = 2.03;
  double spacing_m = 5.0;  ///< metres between frames along a route
};

enum class PlaceKind { kRasterCrop, kProcedural, kRoute };

/// One place, prepared once into data_dir/name.
struct Place {
  std::string name;
  PlaceKind kind = PlaceKind::kRasterCrop;
  std::string raster;              ///< kRasterCrop: key into ProtocolSpec::rasters
  std::array<double, 4> box_m{};   ///< kRasterCrop: west, north, east, south, metres from the raster's NW corner
  std::string world_kind;          ///< kProcedural: suburb, town, industrial, forest, desert
  std::string route;               ///< kRoute: an ECML route folder (io/ecml_route.h)
  std::string sensor;              ///< key into ProtocolSpec::sensors (not for routes)
  std::uint64_t seed = 0;          ///< routes and noise (and the procedural world)
  int drives = 1, frames = 30;
};

enum class FoldRole { kValidation, kTest };

/// One test place and the places its models may train on.
struct Fold {
  std::string name;
  FoldRole role = FoldRole::kValidation;
  std::string land_use;            ///< what the test place holds, in words
  std::string test;                ///< a place name
  std::vector<std::string> train;  ///< place names
  /// Places of the test place's own area that a user adapting a model would have: other drives
  /// (another seed) with the training sensor. They may overlap the test area (that is the
  /// point); `ecml train --protocol P --fold F --adapt` fine-tunes on them. Empty: none.
  std::vector<std::string> adapt;
};

struct ProtocolSpec {
  std::string name;
  std::string file;                   ///< where it was read from
  std::string data_dir;               ///< prepared places
  double min_gap_m = 200;
  eval::EvalProtocol evaluation;      ///< waypoints, map_px, heading_noise_deg, seed
  std::map<std::string, Sensor> sensors;
  std::map<std::string, std::string> rasters;  ///< name -> folder of co-registered GeoTIFFs
  std::map<std::string, Place> places;
  std::vector<Fold> folds;

  const Place& place(const std::string& name) const;
  const Fold& fold(const std::string& name) const;
};

std::string FoldRoleName(FoldRole role);

/// Reads and checks `path`. `${shared}` in paths is `shared_dir` (../shared or $ECML_SHARED at
/// the edge). Throws ecml::Error naming the file, the entry and the problem.
ProtocolSpec LoadProtocol(const std::string& path, const std::string& shared_dir);

/// The distance in metres between two boxes (0 when they touch or overlap).
double BoxGapM(const std::array<double, 4>& a, const std::array<double, 4>& b);

}  // namespace ecml::protocol
