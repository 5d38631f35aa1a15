#pragma once
/// The localizer behind `ecml localize`: its models loaded once (the scorer, the models pooled
/// with it, the cascade's dense proposers), then one scan after another searched on a map (paper
/// Sec. III-D), each answered as a LocalizeReport with its posterior and reliability.
///   Localizer localizer(options);            load and check the models
///   Localization fix = localizer.Run(query); search one scan, report, draw the images asked for
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ecml/core/pose.h"
#include "ecml/core/image.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/localize/report.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/search/cascade.h"
#include "ecml/search/reliability.h"
#include "ecml/search/search.h"
#include "ecml/search/search_kind.h"

namespace ecml::model {
class EnergyNet;
}
namespace ecml::bev {
class BevRenderer;
}

namespace ecml::localize {

struct EnsembleMember;
class EnsemblePoseEnergy;

/// How a Localizer searches. Messages name these fields in backticks (`ensemble_with`); the app
/// that binds flags to them says which flag each is (app/command.h, NameFields).
struct LocalizerOptions {
  // Models.
  std::string model;  ///< the scorer (.ecml); empty: the shipped kDefaultModel pooled with kDefaultPartner
  std::vector<std::string> ensemble_with;  ///< models (files or folders) pooled with `model`; empty: none (or the default's)
  int test_time_turns = 0;                 ///< views per model: 1, 2 or 4 quarter turns; 0: ResolvePool's default
  bool test_time_mirror = false;           ///< each view also mirrored
  std::string proposal_model;              ///< cascade: the dense proposer; empty: the shipped pair
  std::vector<std::string> proposal_ensemble_with;  ///< cascade: dense models pooled with `proposal_model`
  int proposal_test_time_turns = 0;                  ///< cascade: views of each proposer; 0: ResolvePool's default
  search::PrecisionChoice precision = search::PrecisionChoice::kAuto;  ///< auto: bf16 where the CPU has AVX512-BF16 or AMX
  double template_turn_deg = kDefaultTemplateTurnDeg;  ///< dense models: turn a heading's lidar template up to this far
  int threads = 0;                                     ///< CPU threads of the models (0: LibTorch's default)
  /// Every model's BEV for a sensor at any mount (model::ModelSpec::mount_height_m); negative:
  /// each model's own.
  double mount_height_m = -1;
  /// Dense models standardize the map's colours to their training distribution
  /// (model::EnergyNet::set_map_standardize).
  bool map_standardize = false;
  // Search.
  search::SearchKind search = search::SearchKind::kCascade;  ///< a dense model alone: exhaustive under cascade
  search::SearchOptions options;   ///< strides, batch size, memory; headings and roi come from the query
  search::CascadeOptions cascade;
  double heading_tolerance_deg = 10.0;  ///< a query's heading prior +- this many degrees, at 1 degree
  std::vector<int> roi;                 ///< tile centres inside X0,Y0,X1,Y1 in the map's own pixels; empty: all
  std::optional<double> temperature;    ///< of the posterior; none: the model file's (1 for an ensemble)
  search::ReliabilityThresholds reliability;
  // Inputs.
  std::optional<double> map_mpp;  ///< metres per pixel of a map without georeference
  double max_map_pixels = geo::MapLoadOptions{}.max_pixels;
  io::ReadLimits read_limits;     ///< ceilings of the scan readers
  bool progress = true;           ///< map loading bars on stderr
};

/// Throws ecml::Error when the options cannot make a search (the search library's own checks).
void ValidateLocalizerOptions(const LocalizerOptions& options);

/// One scan to localize on one map.
struct LocalizeQuery {
  std::string map, scan;
  std::optional<double> heading_deg;     ///< the compass prior; none: the full circle
  std::optional<double> heading_tolerance_deg;  ///< the prior's +-; none: the options'
  std::optional<EastNorth> truth_crs;    ///< a known position in the CRS of the map's file: adds error_m
  std::optional<LatLon> truth_lat_lon;   ///< the same as latitude and longitude (never used to search)
  search::SearchProgressFn progress;     ///< the search's stages, as they go
  bool heatmap = false, overlay = false; ///< draw these images too
};

/// A fix, and the images the query asked for.
struct Localization {
  LocalizeReport report;
  /// The energy surface over the map (minimum over heading; bright = low energy; the cascade:
  /// the proposal model's surface), on the map's working grid, north up.
  std::optional<Image> heatmap;
  /// The map with the scan's BEV at the estimate (red) and at the truth (green, when known).
  std::optional<Image> overlay;
};

class Localizer {
 public:
  /// Loads and checks the models; throws ecml::Error naming the file or the field at fault.
  explicit Localizer(LocalizerOptions options);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// Localizes one scan; the map stays loaded for the next query on it. Throws ecml::Error for a
  /// bad scan or map (naming the file and the problem).
  Localization Run(const LocalizeQuery& query);
  /// The same for a scan and a map already in memory (the query's `map` and `scan` are not read);
  /// `map` must be on the models' working grid (Map, or geo::SatelliteMap::FromRaster at mpp()).
  Localization Run(const PointCloud& cloud, const geo::SatelliteMap& map, const LocalizeQuery& query);

  // For filters that fuse the scans of a drive (ecml track): the same models' pooled energy,
  // without a report. Dense models only (a dense `model`, or the default pair); throws
  // ecml::Error otherwise.
  /// Throws ecml::Error naming the model unless every model is dense.
  void CheckDense() { DenseViews(); }
  /// The map at `path` on the models' working grid (kept for the next call).
  const geo::SatelliteMap& Map(const std::string& path);
  /// The one-shot search of `cloud` over the whole of `map` (the `roi` if one is set) at `headings`,
  /// with the first `views` of the pooled views (0: all; a coarse search costs a share of it).
  search::SearchResult Search(const PointCloud& cloud, const geo::SatelliteMap& map, const search::HeadingRange& headings,
                              int views = 0);
  /// How many views the pooled energy has (models times test-time views).
  int views();
  /// The pooled energy of `cloud` on `map` for grids of poses (EnsemblePoseEnergy::ScoreGrid each,
  /// indexed by grid.Key, scored over the crop of the map its positions need): the scan's BEVs
  /// and lidar templates are made once for them all. `cloud` and `map` must outlive it.
  std::unique_ptr<EnsemblePoseEnergy> Energy(const PointCloud& cloud, const geo::SatelliteMap& map);
  /// The temperature of the pooled posterior (1 for an ensemble, else the model file's).
  double temperature() const;
  int tile_px() const;
  /// Metres per pixel of the models' working grid.
  double mpp() const;
  /// The BEV of the model's tile, as the reliability evidence reads it.
  const bev::BevRenderer& tile_renderer() const;

 private:
  struct Models;
  /// The dense views the pooled energy is made of; throws unless every model is dense.
  const std::vector<EnsembleMember>& DenseViews();
  search::RegionPx Roi(const geo::SatelliteMap& map) const;

  LocalizerOptions options_;
  std::unique_ptr<Models> models_;
  std::string map_path_;
  double map_texture_ = 0;
  geo::SatelliteMap map_;
};

}  // namespace ecml::localize
