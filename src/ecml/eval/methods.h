#pragma once
/// The methods of the paper's comparison (Table I) behind one verb: localize one waypoint.
/// Every method that scores poses does it through search::SearchEnergies over the same grid
/// (learned models and the Canny baseline alike), so errors and timings compare fairly.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ecml/core/defaults.h"
#include "ecml/core/image.h"
#include "ecml/core/point_cloud.h"
#include "ecml/search/cascade.h"
#include "ecml/search/search.h"
#include "ecml/search/search_kind.h"

namespace ecml::eval {

/// One waypoint as a method sees it: the scan, the cropped map and the candidate poses.
struct Query {
  const PointCloud& cloud;
  const Image& map_rgb;               ///< 3 x m x m in [0, 1]
  const search::PoseGrid& grid;       ///< every tile centre, prior +- noise at 1 deg
  const search::HeadingRange& headings;
  std::uint64_t seed = 0;             ///< per waypoint (the random method)
};

struct Answer {
  search::SearchResult result;  ///< best pose and every pose scored (one for `random`)
  double confidence = 0;        ///< posterior mass near the best pose
  double temperature = 0;       ///< of the posterior over `result.scored`; 0: none (random)
  std::string search;           ///< the search that ran (exhaustive, two-stage, cascade, none)
  /// > 0: the seconds a live run would have taken, for an answer replayed from stored energies
  /// (the two-stage sweep, eval/sweeps.h); the evaluation reports it instead of its own clock.
  double seconds_estimate = 0;
};

class Method {
 public:
  virtual ~Method() = default;
  virtual const std::string& name() const = 0;
  /// What runs: the model file and its search, or "nothing learned".
  virtual std::string description() const = 0;
  virtual Answer Localize(const Query& query) = 0;
};

/// The methods `ecml eval` knows, in the paper's table order.
const std::vector<std::string>& KnownMethods();
/// Whether `name` needs a model file (learned methods).
bool IsLearned(const std::string& name);
/// Why a learned method `name` has no row without a model file, and how to get one: the reason
/// `ecml eval` lists it as skipped.
std::string NoModelReason(const std::string& name);

struct MethodOptions {
  /// The search of learned methods; none: each model's own (dense: exhaustive; others: two-stage).
  std::optional<search::SearchKind> search;
  int stride_px = 3, stride_deg = 2, top_k = 10;  ///< two-stage (paper: m = 3, n = 2, k = 10)
  int batch = 64;                  ///< poses per model batch
  bool bf16 = false;               ///< bf16 inference of model methods
  /// Dense models turn a heading's lidar template up to this angle (EnergyNet::set_template_turn_deg; 0: exact).
  double template_turn_deg = 0.0;
  /// Every model's BEV for a sensor at any mount (ModelSpec::mount_height_m); negative: each
  /// model's own.
  double mount_height_m = -1;
  /// Dense models standardize each search map's colours (model::EnergyNet::set_map_standardize).
  bool map_standardize = false;
  int tile_px = kDefaultTilePx;    ///< the protocol's tile (models must match it)
  double mpp = kDefaultMpp;
  std::string proposal_model;      ///< cascade: the dense model that proposes
  /// cascade: dense models pooled with proposal_model's proposals, each model at
  /// proposal_test_time_turns views (the posterior pooled at temperature 1).
  std::vector<std::string> proposal_ensemble_with;
  int proposal_test_time_turns = 1;
  /// Test-time views of each learned method outside the cascade (localize/ensemble.h): quarter
  /// turns (1, 2 or 4) of the map and scan, and mirrored views; pooled, posterior at temperature 1.
  int test_time_turns = 1;
  bool test_time_mirror = false;
  /// Model files pooled with the method's own model (localize/ensemble.h; dense models, not the
  /// cascade): the `default` method is `ecml localize`'s default pair this way.
  std::vector<std::string> ensemble_with;
  search::CascadeOptions cascade;
};

/// A learned method (ecml-ct, ecml-cnn, siamese, ...) from its model file. Throws ecml::Error
/// when the file cannot be read or its tiles differ from the protocol's.
std::unique_ptr<Method> MakeModelMethod(const std::string& name, const std::string& model_path,
                                        const MethodOptions& options);
/// The Canny baseline (model/canny_energy.h), searched exhaustively like a dense model.
std::unique_ptr<Method> MakeCannyMethod(const MethodOptions& options);
/// A uniformly random pose of the grid (seeded by the query).
std::unique_ptr<Method> MakeRandomMethod();

/// The search options of `method` over `q` with `o`'s two-stage settings and batch.
search::SearchOptions BaseSearch(const MethodOptions& o, const Query& q, search::SearchMethod method);

}  // namespace ecml::eval
