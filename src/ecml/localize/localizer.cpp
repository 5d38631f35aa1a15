#include "ecml/localize/localizer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include <torch/torch.h>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/localize/ensemble.h"
#include "ecml/localize/localize.h"
#include "ecml/model/compute.h"
#include "ecml/model/energy_net.h"
#include "ecml/model/model_file.h"
#include "ecml/search/figures.h"
#include "ecml/search/placed_pose.h"
#include "ecml/search/posterior.h"

namespace ecml::localize {

namespace {

/// A model file loaded for inference at the scorer's precision and template turn.
std::shared_ptr<model::EnergyNet> LoadForInference(const std::string& path, model::Precision precision,
                                                   const LocalizerOptions& o) {
  std::shared_ptr<model::EnergyNet> net = model::LoadModelFile(path, torch::kCPU);
  net->train(false);
  net->set_precision(precision);
  net->set_template_turn_deg(o.template_turn_deg);
  if (o.mount_height_m >= 0) model::SetMountHeight(*net, o.mount_height_m, path);
  net->set_map_standardize(o.map_standardize);
  return net;
}

}  // namespace

void ValidateLocalizerOptions(const LocalizerOptions& o) {
  search::ValidateSearchOptions(o.options);
  search::ValidateCascadeOptions(o.cascade);
}

/// The loaded models: the scorer, the models pooled with it and their views, and the cascade's
/// dense proposers and their views (each Ensemble owns its views' renderers).
struct Localizer::Models {
  std::shared_ptr<model::EnergyNet> net;
  std::string path;
  std::unique_ptr<bev::BevRenderer> renderer;       // the scorer's input (ModelSpec::lidar_px)
  std::unique_ptr<bev::BevRenderer> tile_renderer;  // the tile's BEV (tile_px)
  std::vector<std::string> ensemble_files;          // `ensemble_with`, folders expanded
  std::vector<std::shared_ptr<model::EnergyNet>> member_nets;
  Ensemble ensemble;
  std::vector<EnsembleMember> members;  // the scorer first, then the files; empty: no ensemble
  int turns = 1;                        // test-time quarter turns in effect
  double temperature = 1.0;
  DensePool proposals;  // the cascade's; no views: no cascade
  int proposal_turns = 1;
};

Localizer::Localizer(LocalizerOptions options) : options_(std::move(options)), models_(std::make_unique<Models>()) {
  const LocalizerOptions& a = options_;
  ValidateLocalizerOptions(a);
  Models& m = *models_;
  if (a.threads > 0) model::SetComputeThreads(a.threads);
  m.path = a.model.empty() ? ShippedModelPath(kDefaultModel, "pass `model` or train one with ecml train") : a.model;
  // auto: bf16 where the CPU has bf16 matrix instructions (AVX512-BF16, AMX), else fp32.
  const bool bf16 = a.precision == search::PrecisionChoice::kBf16 ||
                    (a.precision == search::PrecisionChoice::kAuto && ThisCpu().bf16);
  m.net = LoadForInference(m.path, bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32, a);
  model::EnergyNet& net = *m.net;
  m.renderer = std::make_unique<bev::BevRenderer>(model::BevOptionsFor(net.spec()));
  // The evidence and the overlay read the BEV of the tile itself, whatever context the model sees.
  bev::BevOptions tile_bev = m.renderer->options();
  tile_bev.size_px = net.tile_px();
  m.tile_renderer = std::make_unique<bev::BevRenderer>(tile_bev);
  // An ensemble: the other models' energies pooled with this one's (ensemble.h). The default (no
  // `model`, no `ensemble_with`): the shipped pair and its views per model.
  const bool shipped_default = a.model.empty() && a.ensemble_with.empty();
  const Pool pool = ResolvePool(shipped_default, a.ensemble_with, a.test_time_turns, net.dense());
  m.ensemble_files = pool.files;
  m.turns = pool.test_time_turns;
  if (!m.ensemble_files.empty() || m.turns > 1 || a.test_time_mirror) {
    if (a.search == search::SearchKind::kCascade && !net.dense())
      Fail(m.ensemble_files.empty() ? "`test_time_turns` and `test_time_mirror`" : "`ensemble_with`",
           " pools energies searched exhaustively or in two stages, not the cascade's scorer: "
           "pass `search` two-stage or exhaustive, or a dense `model` (", m.path, " is a ", net.spec().arch, ")");
    m.ensemble.Add(net, m.path);
    for (const std::string& file : m.ensemble_files) {
      std::shared_ptr<model::EnergyNet> other = LoadForInference(file, net.precision(), a);
      // A dense scorer's pooled energy is searched exhaustively: a CCT member would score every pose.
      if (net.dense() && !other->dense() && a.search == search::SearchKind::kCascade)
        Fail("`ensemble_with` ", file, ": a ", other->spec().arch, " model pooled with the dense ", m.path,
             " would be searched over every pose; pass `search` two-stage, or dense members only");
      m.ensemble.Add(*other, file);
      m.member_nets.push_back(std::move(other));
    }
    m.members = m.ensemble.Views(m.turns, a.test_time_mirror);  // names a file whose tiles differ
  }
  // The pooled energies are already over each member's temperature: the ensemble's posterior is at 1.
  m.temperature = a.temperature.value_or(m.members.empty() ? net.spec().temperature : 1.0);
  // The cascade: dense models propose, the scorer refines. A dense scorer alone needs no proposals.
  // The proposals are pooled as the dense search alone pools them: by default the shipped pair
  // at its views, else `proposal_model` with `proposal_ensemble_with` (ResolvePool).
  if (a.search == search::SearchKind::kCascade && !net.dense()) {
    const bool shipped_proposals = a.proposal_model.empty() && a.proposal_ensemble_with.empty();
    const std::string proposal_path =
        a.proposal_model.empty()
            ? ShippedModelPath(kDefaultProposalModel,
                               "the cascade search needs a dense proposal model: pass `proposal_model` (a model "
                               "of arch siamese or rsl) or use `search` two-stage")
            : a.proposal_model;
    const Pool proposal_pool = ResolvePool(shipped_proposals, a.proposal_ensemble_with, a.proposal_test_time_turns,
                                           /*dense=*/true, "`proposal_ensemble_with`");
    std::vector<std::string> files{proposal_path};
    files.insert(files.end(), proposal_pool.files.begin(), proposal_pool.files.end());
    m.proposal_turns = proposal_pool.test_time_turns;
    m.proposals = LoadDensePool(
        files, m.proposal_turns, [&](const std::string& file) { return LoadForInference(file, net.precision(), a); },
        "`proposal_model`", "`proposal_ensemble_with`");
  }
}

Localizer::~Localizer() = default;

namespace {

/// The searched area into the report (MAP's own pixels), with a warning when the estimate lies on
/// its edge (the vehicle may be beyond it) or the truth outside it (no fix could reach it).
void ReportSearchedArea(const geo::SatelliteMap& map, const search::PoseGrid& area, const MapPose& best,
                        const std::optional<PixelXY>& truth_px, LocalizeReport* report) {
  const PixelXY a = map.PixelToSource({double(area.x_min()), double(area.y_min())});
  const PixelXY b = map.PixelToSource({double(area.x_max()), double(area.y_max())});
  const auto round = [](double v) { return std::round(v * 1e6) / 1e6; };  // no 31.99999999978 for 32
  report->searched_px = {round(std::min(a.x, b.x)), round(std::min(a.y, b.y)), round(std::max(a.x, b.x)),
                         round(std::max(a.y, b.y))};
  const auto box = [&] {
    std::ostringstream s;
    s.precision(6);
    s << "tile centres x " << report->searched_px[0] << " .. " << report->searched_px[2] << ", y "
      << report->searched_px[1] << " .. " << report->searched_px[3] << " px of the map " << map.source_path();
    return s.str();
  };
  const double half_tile_m = 0.5 * area.tile_px() * map.mpp();
  const bool on_edge = area.num_x() > 1 && area.num_y() > 1 &&
                       (best.x_px <= area.x_min() || best.x_px >= area.x_max() || best.y_px <= area.y_min() ||
                        best.y_px >= area.y_max());
  if (on_edge)
    log::Warn("the estimate lies on the edge of the searched area (", box(), "): the vehicle may be beyond it, nearer ",
              "the map's border than half a tile (", std::lround(half_tile_m), " m) or off the map; a map reaching ",
              "past the vehicle on every side can tell");
  if (truth_px && (truth_px->x < area.x_min() - 0.5 || truth_px->x > area.x_max() + 0.5 ||
                   truth_px->y < area.y_min() - 0.5 || truth_px->y > area.y_max() + 0.5))
    log::Warn("the truth lies outside the searched area (", box(), "): no fix can reach it; the map must reach at ",
              "least half a tile (", std::lround(half_tile_m), " m) past the vehicle");
}

}  // namespace

Localization Localizer::Run(const LocalizeQuery& q) {
  const geo::SatelliteMap& map = Map(q.map);
  return Run(io::ReadPointCloud(q.scan, options_.read_limits), map, q);
}

Localization Localizer::Run(const PointCloud& cloud, const geo::SatelliteMap& map, const LocalizeQuery& q) {
  Models& m = *models_;
  model::EnergyNet& net = *m.net;
  const double mpp = net.spec().mpp;
  if (std::abs(map.mpp() - mpp) > 1e-6 * mpp)
    Fail("map ", map.source_path().empty() ? std::string("(in memory)") : map.source_path(), ": ", map.mpp(),
         " m/px, but the models work at ", mpp, " m/px");
  if (q.heading_deg && !(std::isfinite(*q.heading_deg) && std::abs(*q.heading_deg) <= 360))
    Fail("`heading_deg` must be a finite number of degrees within -360..360, got ", *q.heading_deg);
  if (q.heading_tolerance_deg && !(*q.heading_tolerance_deg >= 0 && *q.heading_tolerance_deg <= 360))
    Fail("`heading_tolerance_deg` must be within 0..360 degrees, got ", *q.heading_tolerance_deg);
  const double map_texture = &map == &map_ ? map_texture_ : search::MapTexture(map.rgb());
  search::SearchOptions options = options_.options;
  // A dense scorer alone is searched exhaustively: one pass per heading scores every pose.
  const bool cascade = options_.search == search::SearchKind::kCascade && !m.proposals.views.empty();
  options.method =
      options_.search == search::SearchKind::kTwoStage ? search::SearchMethod::kTwoStage : search::SearchMethod::kExhaustive;
  options.headings = search::HeadingRange{q.heading_deg, q.heading_tolerance_deg.value_or(options_.heading_tolerance_deg)};
  options.progress = q.progress;
  if (!options_.roi.empty()) options.roi = Roi(map);
  options.posterior_temperature = m.temperature;  // a large map's search sums its posterior as it goes
  search::SearchResult r, proposal_surface;      // the cascade's heatmap shows the proposal energy
  Localization out;
  LocalizeReport& report = out.report;
  double cascade_confidence = 0.0;
  double posterior_temperature = m.temperature;
  if (cascade) {
    const search::CascadeOptions c = search::WithPooledProposals(options_.cascade, m.temperature);
    posterior_temperature = search::RefinedPosteriorTemperature(c);
    search::CascadeResult cr = LocalizeCascade(m.proposals.views, net, *m.renderer, cloud, map, options, c);
    cascade_confidence = search::CascadeConfidence(cr, map.mpp(), c.proposal_temperature);
    r = std::move(cr.result);
    proposal_surface.scored = std::move(cr.proposed);
    report.stages = cr.stages;
    CascadeReport& cascade_report = report.cascade.emplace();
    cascade_report.proposals = c.proposals;
    cascade_report.radius_px = c.radius_px;
    cascade_report.radius_deg = c.radius_deg;
    cascade_report.nms_px = c.nms_px;
    cascade_report.coverage = cr.coverage;
    cascade_report.proposal_models = m.proposals.files;
    cascade_report.proposal_test_time_turns = m.proposal_turns;
    cascade_report.proposal_pool_weight = c.proposal_weight;
    cascade_report.pose = search::CascadePoseName(c.pose);
    cascade_report.proposal_mass = cr.proposal_mass;
    cascade_report.chosen_proposal = cr.chosen_proposal;  // refine_confidence: once the posterior is known
  } else {
    bool all_dense = net.dense();
    if (m.members.empty()) {
      r = Localize(net, *m.renderer, cloud, map, options);
    } else {
      r = LocalizeEnsemble(m.members, cloud, map, options);
      for (const EnsembleMember& member : m.members) all_dense = all_dense && member.model->dense();
    }
    report.stages.push_back({all_dense ? "dense" : search::SearchMethodName(options.method), r.pairs_scored, r.seconds});
  }
  // The pose reported is the posterior's mode (the cascade picks its own, search::CascadePose).
  const search::Posterior post = cascade ? search::ComputePosterior(r, map.mpp(), posterior_temperature)
                                         : search::MoveBestToPosteriorMode(r, map.mpp(), posterior_temperature);

  std::optional<PixelXY> truth_px;
  if (q.truth_crs) {
    const EastNorth truth = map.SourceCrsToCrs(*q.truth_crs);  // given in the map file's own CRS
    truth_px = map.CrsToPixel(truth);
    report.error_m = search::PositionErrorM(map, PixelXY{r.best.x_px, r.best.y_px}, truth);
  } else if (q.truth_lat_lon && map.georeferenced()) {
    truth_px = map.LatLonToPixel(*q.truth_lat_lon);
    report.error_m = search::PositionErrorM(map, PixelXY{r.best.x_px, r.best.y_px}, map.PixelToCrs(*truth_px));
  }
  report.best = search::PlacePose(map, r.best.x_px, r.best.y_px, RadToDeg(r.best.heading_rad));
  ReportSearchedArea(map, search::PoseGrid(map.width(), map.height(), net.tile_px(), options.headings, options.roi),
                     r.best, truth_px, &report);
  if (map.georeferenced()) report.crs = map.crs_name();
  report.energy = r.energy;
  // The cascade's confidence: the proposal posterior's mass near the best pose (the scorer's own
  // posterior covers only the refined poses; its mass there times the coverage is reported too).
  report.confidence = cascade ? cascade_confidence : post.confidence;
  if (report.cascade) report.cascade->refine_confidence = post.confidence * report.cascade->coverage;
  report.posterior = post;
  for (const search::Hypothesis& h : post.hypotheses)
    report.hypotheses.push_back({search::PlacePose(map, h.x_px, h.y_px, h.heading_deg), h.energy, h.probability});
  report.pairs_scored = r.pairs_scored;
  report.seconds = r.seconds;
  report.search = cascade                                         ? "cascade"
                  : net.dense() && options_.search == search::SearchKind::kCascade ? "exhaustive"
                                                                  : search::SearchMethodName(options.method);
  report.precision = net.precision() == model::Precision::kBFloat16 ? "bf16" : "fp32";
  report.template_turn_deg = options_.template_turn_deg;
  report.ensemble_with = m.ensemble_files;
  report.test_time_turns = m.turns;
  report.test_time_mirror = options_.test_time_mirror;
  // Is it lost? The BEV at the best heading, the map's texture, the posterior's shape.
  const search::HeadingRange& range = options.headings;
  const double best_deg = RadToDeg(r.best.heading_rad);
  const Image tile_bev = m.tile_renderer->Render(cloud, r.best.heading_rad);
  report.evidence = search::GatherReliabilityEvidence(post, report.confidence, tile_bev, map_texture, best_deg,
                                                      range.prior_deg.value_or(best_deg),
                                                      range.prior_deg ? range.tolerance_deg : 180.0);
  report.reliability = search::AssessReliability(report.evidence, options_.reliability);
  if (q.heatmap)
    out.heatmap = cascade ? search::EnergyHeatmap(proposal_surface, map.rgb(), 0)
                          : search::EnergyHeatmap(r, map.rgb(),
                                                  options.method == search::SearchMethod::kTwoStage ? options.stride_px - 1 : 0);
  if (q.overlay) out.overlay = search::PoseOverlay(map.rgb(), tile_bev, r.best, truth_px);
  return out;
}

const std::vector<EnsembleMember>& Localizer::DenseViews() {
  Models& m = *models_;
  if (!m.net->dense())
    Fail("`model` ", m.path, " (arch ", m.net->spec().arch,
         ") scores tiles: fusing scans needs a dense model (siamese, rsl; the default pair is dense)");
  if (m.members.empty()) {  // a dense model alone at one view
    m.ensemble.Add(*m.net, m.path);
    m.members = m.ensemble.Views(1, options_.test_time_mirror);
  }
  for (const EnsembleMember& member : m.members)
    if (!member.model->dense())
      Fail("`ensemble_with` ", member.name, ": fusing scans needs dense models only");
  return m.members;
}

search::SearchResult Localizer::Search(const PointCloud& cloud, const geo::SatelliteMap& map,
                                       const search::HeadingRange& headings, int first_views) {
  std::vector<EnsembleMember> views = DenseViews();
  if (first_views > 0 && first_views < static_cast<int>(views.size())) views.resize(first_views);
  search::SearchOptions options = options_.options;
  options.method = search::SearchMethod::kExhaustive;
  options.headings = headings;
  if (!options_.roi.empty()) options.roi = Roi(map);
  options.posterior_temperature = models_->temperature;
  return LocalizeEnsemble(views, cloud, map, options);
}

std::unique_ptr<EnsemblePoseEnergy> Localizer::Energy(const PointCloud& cloud, const geo::SatelliteMap& map) {
  return std::make_unique<EnsemblePoseEnergy>(DenseViews(), cloud, map, options_.options.batch_size);
}

int Localizer::views() { return static_cast<int>(DenseViews().size()); }

double Localizer::temperature() const { return models_->temperature; }

int Localizer::tile_px() const { return models_->net->tile_px(); }

double Localizer::mpp() const { return models_->net->spec().mpp; }

const bev::BevRenderer& Localizer::tile_renderer() const { return *models_->tile_renderer; }

const geo::SatelliteMap& Localizer::Map(const std::string& path) {
  if (path != map_path_) {
    geo::MapLoadOptions o;
    o.mpp = models_->net->spec().mpp;
    o.source_mpp = options_.map_mpp;
    o.max_pixels = options_.max_map_pixels;
    o.progress = options_.progress;
    map_ = geo::SatelliteMap::Load(path, o);
    if (options_.map_mpp && map_.georeferenced())
      log::Warn("map ", path, " is georeferenced: its own resolution is used, and the resolution given for a plain "
                "image (`source_mpp` ", *options_.map_mpp, " m/px) is ignored");
    map_path_ = path;
    map_texture_ = search::MapTexture(map_.rgb());
  }
  return map_;
}

search::RegionPx Localizer::Roi(const geo::SatelliteMap& map) const {
  const std::vector<int>& roi = options_.roi;
  const PixelXY a = map.SourceToPixel(PixelXY{static_cast<double>(roi[0]), static_cast<double>(roi[1])});
  const PixelXY b = map.SourceToPixel(PixelXY{static_cast<double>(roi[2]), static_cast<double>(roi[3])});
  // Inclusive, and robust to the transforms' rounding (21.9999999998 is pixel 22).
  const auto up = [](double v) { return static_cast<int>(std::ceil(v - 1e-6)); };
  const auto down = [](double v) { return static_cast<int>(std::floor(v + 1e-6)); };
  return search::RegionPx{up(std::min(a.x, b.x)), up(std::min(a.y, b.y)), down(std::max(a.x, b.x)),
                          down(std::max(a.y, b.y))};
}

}  // namespace ecml::localize
