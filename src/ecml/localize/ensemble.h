#pragma once
/// An ensemble of energy models (the model notes in CHANGELOG.md): several models trained apart miss
/// different poses, and pooling their energies beats each of them on places no training touched.
///   members = {{model, renderer, temperature}, ...}
///   energy = EnsemblePoseEnergy(members, scan, map)   E(pose) = (1/K) sum_k E_k(pose) / T_k
///   result = SearchEnergies(energy, grid, options); posterior at temperature 1
/// Dividing each member's energy by its own posterior temperature puts every member on the
/// scale its own softmax sees, so the pooled posterior at temperature 1 is the normalised product
/// of the members' posteriors to the power 1/K (log-linear pooling).
/// A member may also see the map and the scan turned by quarter turns (test-time augmentation):
/// the same model on the map rotated by 90 k degrees counter-clockwise and the scan drawn at
/// heading + 90 k scores each pose from another view, since neither tower is rotation-invariant;
/// or mirrored: the map flipped east-west, the scan flipped left-right, heading 180 - h.
#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/point_cloud.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/model/energy_model.h"
#include "ecml/model/energy_net.h"
#include "ecml/search/cascade.h"
#include "ecml/localize/localize.h"
#include "ecml/search/search.h"

namespace ecml::localize {

/// One model of an ensemble: the model (eval mode), the renderer of its own BEV input, and the
/// temperature its energies are divided by (normally its model file's).
struct EnsembleMember {
  model::EnergyModel* model = nullptr;
  const bev::BevRenderer* renderer = nullptr;
  double temperature = 1.0;
  std::string name;  ///< for messages: the model file, say
  /// The view: the map turned by quarter_turns x 90 degrees counter-clockwise (0..3), the
  /// headings by as much; every pose is mapped into the turned map and scored there.
  int quarter_turns = 0;
  /// The view is mirrored first (map flipped east-west, scan y -> -y, heading -> 180 - heading),
  /// then turned.
  bool mirrored = false;
};

/// `members`, each also mirrored (twice as many views).
std::vector<EnsembleMember> WithMirror(const std::vector<EnsembleMember>& members);

/// Models gathered into an ensemble, each with a renderer of its own BEV input (owned here) and
/// its model file's temperature; Views() gives the members at the test-time views asked for.
class Ensemble {
 public:
  /// Adds `net` (eval mode, kept alive by the caller); `name` names it in messages.
  void Add(model::EnergyNet& net, std::string name);
  /// Every model at each view: WithMirror when `mirror`, then WithQuarterTurns(`turns`). Throws
  /// ecml::Error as CheckEnsembleMembers and WithQuarterTurns do.
  std::vector<EnsembleMember> Views(int turns, bool mirror) const;

 private:
  std::vector<std::unique_ptr<bev::BevRenderer>> renderers_;
  std::vector<EnsembleMember> members_;
};

/// Dense models loaded once and pooled at some views: the cascade's proposals, as `ecml localize`
/// and `ecml eval` make them. The pool owns its models and renderers (moving it keeps the views'
/// pointers valid).
struct DensePool {
  std::vector<std::string> files;
  std::vector<std::shared_ptr<model::EnergyNet>> nets;
  Ensemble ensemble;
  std::vector<EnsembleMember> views;  ///< every model at `turns` quarter turns
};

/// Reads a model file as its caller needs it (device, precision, checks against its protocol).
using ModelLoader = std::function<std::shared_ptr<model::EnergyNet>(const std::string& file)>;

/// `files` through `load`, pooled at `turns` views (1, 2 or 4). A model that is not dense is an
/// ecml::Error naming the file and `first_field` for files[0], `other_field` for the others.
DensePool LoadDensePool(const std::vector<std::string>& files, int turns, const ModelLoader& load,
                        const std::string& first_field, const std::string& other_field);

/// The pose of a W x H map's grid in the mirrored map: (x, y) -> (W - x, y), heading 180 - h.
search::GridPose MirrorPose(const search::GridPose& pose, int width);

/// `members`, each repeated at 0, 1, .., turns - 1 quarter turns (turns 1: as given; 2: also the
/// half turn; 4: every quarter turn). Throws ecml::Error unless turns is 1, 2 or 4.
std::vector<EnsembleMember> WithQuarterTurns(const std::vector<EnsembleMember>& members, int turns);

/// The pose of a W x H map's grid in the map turned by `quarter_turns` x 90 degrees
/// counter-clockwise: tile centres (pixel corners) map exactly, (x, y) -> (y, W - x) per turn.
search::GridPose TurnPose(const search::GridPose& pose, int width, int height, int quarter_turns);

/// Throws ecml::Error naming the member when the members do not score the same poses: every
/// member needs the first one's tile size (the pose grid) and resolution (the map's pixels), and
/// a turned or mirrored view an even tile size.
/// Their BEV inputs may differ: each renders the scan itself.
void CheckEnsembleMembers(const std::vector<EnsembleMember>& members);

/// The BEVs of one scan shared by every view of an ensemble: each renderer draws the scan once
/// per heading, and every view is made from that render as its map is made from the map: a
/// turned view's BEV is the render at heading - 90 k turned by torch::rot90 like the map, a
/// mirrored view's the render at 180 - heading flipped east-west like the map. That is what
/// rendering the turned or mirrored scan draws, but for points that lie on a pixel edge.
/// Safe to call from several threads (the views score in parallel).
class SharedBevs {
 public:
  explicit SharedBevs(const PointCloud& cloud) : cloud_(cloud) {}
  /// The BEV [Cl, d, d] (CPU) that `member`'s view sees at the view's heading `heading_deg`.
  torch::Tensor ViewBev(const EnsembleMember& member, double heading_deg);
  /// How many BEVs have been rendered.
  int renders();

 private:
  const PointCloud& cloud_;
  std::optional<bev::GroundPlane> plane_;  // fitted once, when a renderer with the ground reference needs it
  std::mutex mutex_;  // guards renders_ and plane_
  std::map<std::pair<const bev::BevRenderer*, long long>, torch::Tensor> renders_;  // by heading in µdeg
};

/// The pooled energy of candidate poses over one map, (1/K) sum_k E_k / T_k. Each member scores
/// through its own ModelPoseEnergy (a dense member computes every pose per heading once); their
/// BEVs come from one SharedBevs. A call that brings headings not scored before runs the views
/// side by side on up to LibTorch's thread count of worker threads, each with an equal share of
/// the threads (one each on two cores; the largest BEVs first), since one view's lidar tower, one
/// heading at a time, keeps a second thread idle (ecml_bench_model --benchmark_filter=BM_DenseParts);
/// the pooled sum keeps the views' order, so the result does not depend on the schedule.
class EnsemblePoseEnergy {
 public:
  /// rgb [3, H, W] in [0, 1] at the members' resolution. Throws ecml::Error as
  /// CheckEnsembleMembers and ModelPoseEnergy do.
  EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud, const torch::Tensor& rgb,
                     int batch_size = 256);
  /// The same over a map file's pixels (its resolution checked against the renderers'), which
  /// are read in place: `map`, like `cloud`, must outlive the energy.
  EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                     const geo::SatelliteMap& map, int batch_size = 256);

  std::vector<float> operator()(const std::vector<search::GridPose>& poses);

  /// The pooled energy of every pose of `grid`, indexed by grid.Key (heading, row, column): the
  /// energies operator() gives, computed view by view instead of heading by heading. Each view's
  /// map features and spectrum (80 MB a dense view on a 768-px map) go once its headings are
  /// done, so only the views in progress (one per worker thread) hold theirs. For exhaustive
  /// searches of dense members; `progress(done, total)` counts poses of the grid (from the
  /// workers, one call at a time). A grid over part of the map (a region of interest) is scored
  /// over its crop alone when every view's features see a bounded margin (ScoreWindows).
  /// `heading_step` > 1 scores every heading_step-th heading of the grid (and a non-circular
  /// grid's last), the headings between them linearly interpolated (a tracker's support, where the
  /// headings are many and the positions few: fewer tower passes and correlations).
  std::vector<float> ScoreGrid(const search::PoseGrid& grid, const std::function<void(std::size_t, std::size_t)>& progress = {},
                               int heading_step = 1);

  /// The energies of one heading over a window of the grid's positions: x0 .. x0 + w - 1,
  /// y0 .. y0 + h - 1 (map pixel corners), row by row.
  using WindowFn = std::function<void(int heading_index, int x0, int y0, int w, int h, const float* energies)>;
  /// ScoreGrid window by window: the grid's positions in windows of at most `window` a side
  /// (0: one window), each scored by the views over its own crop of the map with the margin
  /// their features see (the context around a tile plus EnergyModel::map_feature_radius), which
  /// gives the energies of the whole map; `visit` gets each window's headings in turn. Features,
  /// spectra and energies are then held for one window at a time, whatever the map's size. A view
  /// whose features depend on the whole map (map_feature_radius -1) makes it one window.
  /// `progress(done, total)` counts poses of the grid.
  void ScoreWindows(const search::PoseGrid& grid, int window, const WindowFn& visit,
                    const std::function<void(std::size_t, std::size_t)>& progress = {});
  /// How many windows ScoreWindows takes for `grid`.
  int Windows(const search::PoseGrid& grid, int window) const;

  /// Whether every view's model is dense (scores every position of a heading in one pass).
  bool dense() const;

  /// How many BEVs the views have rendered so far (one per member renderer and heading).
  int bev_renders() const { return bevs_->renders(); }

 private:
  /// The same, with renders shared with another energy (a window's, ScoreWindows).
  /// The lidar templates of each view (ModelPoseEnergy::share_templates), shared with the
  /// energies of its crops like the renders.
  using ViewTemplates = std::vector<std::map<double, torch::Tensor>>;
  EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud, const torch::Tensor& rgb,
                     int batch_size, std::shared_ptr<SharedBevs> bevs, std::shared_ptr<ViewTemplates> templates);
  /// Pixels a window's crop reaches beyond its tiles; -1 when a view cannot be windowed.
  int WindowMargin() const;
  /// Whether `poses` hold a heading that no call has brought before (and remembers them).
  bool NewHeadings(const std::vector<search::GridPose>& poses);
  /// View k's energy, made (its map features computed) when first asked for.
  ModelPoseEnergy& View(std::size_t k);
  /// `pose` of the map as given, in view k's turned or mirrored map.
  search::GridPose ViewPose(std::size_t k, const search::GridPose& pose) const;

  std::vector<EnsembleMember> members_;
  const PointCloud& cloud_;
  torch::Tensor rgb_;  // the map as given, [3, H, W]
  int batch_size_ = 256;

  std::shared_ptr<SharedBevs> bevs_;
  std::shared_ptr<ViewTemplates> templates_;
  std::set<long long> headings_seen_;  // in µdeg
  std::vector<std::size_t> order_;     // the views by falling cost (BEV area): the schedule's order
  std::vector<std::unique_ptr<ModelPoseEnergy>> energies_;  // per view; empty until made, and again after ScoreGrid
  std::vector<float> scale_;  // 1 / (K T_k)
  std::vector<int> turns_;    // each member's quarter turns
  std::vector<bool> mirrored_;
  int width_ = 0, height_ = 0;  // of the map as given
};

/// SearchEnergies over `energy`'s pooled energy. The exhaustive search of dense views goes view
/// by view (ScoreGrid; progress as "exhaustive search") and reads the pooled energies from there:
/// the same result, with each view's map features released once its headings are done. A grid
/// of more than options.max_kept_poses poses, or of more than one window of
/// options.window_positions, is scored window by window (ScoreWindows) into a PosteriorStream at
/// options.posterior_temperature: the same best pose, `scored` holding the lowest energies and
/// `sums` the rest, in memory that does not grow with the map. What LocalizeEnsemble,
/// training-time validation and `ecml eval` search an ensemble with.
search::SearchResult SearchEnsemble(EnsemblePoseEnergy& energy, const search::PoseGrid& grid, const search::SearchOptions& options);

/// Localize (localize.h) with an ensemble's pooled energy; the caller takes the posterior at
/// temperature 1. Throws ecml::Error as Localize and CheckEnsembleMembers do.
search::SearchResult LocalizeEnsemble(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const search::SearchOptions& options);

/// The cascade (search/cascade.h) whose proposal energy is `proposals`' pooled energy (dense views, each
/// over its own temperature), scored window by window (ScoreWindows, progress "cascade
/// proposals"); `scorer` refines. The pooled posterior is at temperature 1, so the result's
/// coverage and CascadeConfidence are at 1 too. Throws ecml::Error when a view is not dense
/// (it would score every pose of the grid one by one) or as CascadeSearch does.
search::CascadeResult CascadeEnsemble(EnsemblePoseEnergy& proposals, const search::PoseEnergyFn& scorer, const search::PoseGrid& grid,
                              const search::SearchOptions& options, const search::CascadeOptions& cascade);

/// LocalizeCascade (localize.h) with the pooled proposals of `proposal_views` (Ensemble::Views
/// of dense models: the shipped pair, say, as the dense search alone pools it). Throws
/// ecml::Error as LocalizeCascade and CheckEnsembleMembers do.
search::CascadeResult LocalizeCascade(const std::vector<EnsembleMember>& proposal_views, model::EnergyModel& scorer,
                              const bev::BevRenderer& scorer_renderer, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const search::SearchOptions& options, const search::CascadeOptions& cascade);

}  // namespace ecml::localize
