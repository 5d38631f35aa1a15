#pragma once
/// `ecml bench`'s arguments and its parts: the machine's rates, the query scene, the models
/// (bench_parts.cpp); bench.cpp times the searches with them.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "ecml/core/enum_names.h"
#include "ecml/core/point_cloud.h"
#include "ecml/core/pose.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/model/energy_net.h"
#include "ecml/search/cascade.h"
#include "ecml/search/search.h"

namespace ecml::app {

using Clock = std::chrono::steady_clock;

/// The searches `ecml bench` times: ecml localize's default (the dense pair pooled over its views),
/// the cascade (dense proposals refined by the CCT), the dense proposal model alone at one view,
/// the paper's two stages with the CCT.
enum class BenchSearch { kDefault, kCascade, kDense, kTwoStage };

struct BenchArgs {
  std::string model, proposal_model, map, scan;
  std::vector<std::string> ensemble_with;  // dense models pooled with --proposal-model ("ensemble")
  int test_time_turns = 0;                 // ... each seen at this many quarter turns (0: localize's default)
  bool test_time_mirror = false;           // ... and mirrored
  std::optional<double> heading_deg;
  int queries = 3, exhaustive_queries = 0, map_px = 192, threads = 0, rate_side = 32;
  double heading_tolerance_deg = 10.0;
  double template_turn_deg = localize::kDefaultTemplateTurnDeg;  // as ecml localize --template-turn-deg, for every dense model
  std::uint64_t seed = 1;
  bool json = false, no_progress = false;
  std::vector<BenchSearch> searches{BenchSearch::kDefault, BenchSearch::kCascade, BenchSearch::kDense,
                                    BenchSearch::kTwoStage};
  search::CascadeOptions cascade;
};

double Seconds(Clock::time_point since);
/// The median (the mean of the middle two of an even count); NaN when empty.
double Median(std::vector<double> v);
/// TFLOP/s of a 2048^2 GEMM in `dtype` (the fast precision's: bf16 where native, else fp32).
double GemmTflops(torch::ScalarType dtype);
/// Pairs per second of `net` scoring a window of side x side tiles (one BEV), median of 3 runs.
double PairsPerSecond(model::EnergyNet& net, model::Precision precision, int side);

/// One query: a map, a scan and the truth on that map (when known), the heading prior.
struct Query {
  geo::SatelliteMap map;
  PointCloud cloud;
  double prior_deg = 0;
  std::optional<PixelXY> truth;
};

/// The scene of the queries: a procedural town with a simulated drive (one frame per query,
/// each on its own map_px map around the frame at a random offset), or the given map and scan.
std::vector<Query> MakeQueries(const BenchArgs& a, double mpp, int tile_px, const std::filesystem::path& tmp);

/// The model file at `path`, in eval mode; an untrained model of `arch` when `path` is empty.
std::shared_ptr<model::EnergyNet> LoadOrCreate(const std::string& path, const std::string& arch);

/// Whether two searches found the same pose (within 1 px and 1 degree).
bool Agree(const search::SearchResult& a, const search::SearchResult& b);

}  // namespace ecml::app

namespace ecml {

template <>
struct EnumNames<app::BenchSearch> {
  static const std::vector<std::pair<app::BenchSearch, std::string>>& Table() {
    static const std::vector<std::pair<app::BenchSearch, std::string>> table{{app::BenchSearch::kDefault, "default"},
                                                                            {app::BenchSearch::kCascade, "cascade"},
                                                                            {app::BenchSearch::kDense, "dense"},
                                                                            {app::BenchSearch::kTwoStage, "two-stage"}};
    return table;
  }
};

}  // namespace ecml
