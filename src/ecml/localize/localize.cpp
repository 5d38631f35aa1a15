#include "ecml/localize/localize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "ecml/core/error.h"
#include "ecml/model/image_tensor.h"
#include "ecml/search/cascade.h"
#include "ecml/localize/ensemble.h"
#include "ecml/search/pose_grid.h"

namespace ecml::localize {

using namespace search;  // the torch-free search this glue feeds (search/)

namespace {

/// Throws ecml::Error when the map's resolution is not the renderer's.
void CheckMapResolution(const geo::SatelliteMap& map, const bev::BevRenderer& renderer) {
  const double mpp = renderer.options().mpp;
  if (std::abs(map.mpp() - mpp) > 1e-6 * mpp)
    Fail("map ", map.source_path().empty() ? std::string("(in memory)") : map.source_path(), ": ",
         map.mpp(), " m/px, but the model works at ", mpp, " m/px");
}

/// The map's RGB [3, H, W]; throws ecml::Error when its resolution is not the renderer's.
torch::Tensor RgbAtRendererResolution(const geo::SatelliteMap& map, const bev::BevRenderer& renderer) {
  CheckMapResolution(map, renderer);
  return model::ImageToTensor(map.rgb());
}

}  // namespace

ModelPoseEnergy::ModelPoseEnergy(model::EnergyModel& model, const bev::BevRenderer& renderer,
                                 const PointCloud& cloud, const geo::SatelliteMap& map, int batch_size)
    : ModelPoseEnergy(model, renderer, cloud, RgbAtRendererResolution(map, renderer),
                      batch_size) {}

ModelPoseEnergy::ModelPoseEnergy(model::EnergyModel& model, const bev::BevRenderer& renderer,
                                 const PointCloud& cloud, torch::Tensor rgb, int batch_size, BevSource bevs)
    : model_(model), renderer_(renderer), cloud_(cloud), batch_size_(batch_size), source_(std::move(bevs)) {
  CheckModelInput();
  ECML_CHECK(batch_size > 0, "batch size ", batch_size);
  ECML_CHECK(rgb.dim() == 3 && rgb.size(0) == 3, "map tensor ", rgb.sizes(), ": [3, H, W] expected");
  map_ = rgb.to(model.device(), torch::kFloat).contiguous();
  if (!source_) Bev(0.0);  // fails early (ecml::Error) when no point passes the height threshold
  if (model_.dense()) {
    torch::NoGradGuard no_grad;
    features_ = model_.MapFeatures(map_);
  }
}

ModelPoseEnergy::~ModelPoseEnergy() {
  if (features_.defined()) model_.ForgetMapFeatures(features_);
}

void ModelPoseEnergy::CheckModelInput() const {
  if (renderer_.options().size_px != model_.lidar_px() || renderer_.channels() != model_.lidar_channels())
    Fail("the BEV (", renderer_.channels(), " x ", renderer_.options().size_px, " x ",
         renderer_.options().size_px, ") is not the model's input (", model_.lidar_channels(), " x ",
         model_.lidar_px(), " x ", model_.lidar_px(), ")");
}

double ModelPoseEnergy::TemplateAnchor(double heading_deg, double turn_deg) {
  const double step = 2.0 * turn_deg;
  return step * std::round(heading_deg / step);
}

void ModelPoseEnergy::ScoreHeadingsTurned(const std::vector<double>& headings) {
  const double turn = model_.template_turn_deg();
  std::map<double, std::vector<double>> by_anchor;  // anchor -> its new headings (distinct, as given)
  for (double h : headings)
    if (!dense_.count(h)) by_anchor[TemplateAnchor(h, turn)].push_back(h);
  torch::NoGradGuard no_grad;
  for (const auto& [anchor, group] : by_anchor) {
    std::vector<double> turns;
    for (double h : group) turns.push_back(h - anchor);
    std::map<double, torch::Tensor>& templates = shared_templates_ ? *shared_templates_ : templates_;
    auto kept = templates.find(anchor);
    if (kept == templates.end()) kept = templates.emplace(anchor, model_.TurnableTemplate(Bev(anchor).unsqueeze(0))).first;
    const torch::Tensor scores =
        model_.ScoreTurnedTemplate(kept->second, turns, features_).to(torch::kCPU, torch::kFloat32);
    for (std::size_t t = 0; t < group.size(); ++t) KeepDense(group[t], scores[static_cast<int64_t>(t)].contiguous());
  }
}

void ModelPoseEnergy::KeepDense(double heading, torch::Tensor scores) {
  dense_bytes_ += scores.numel() * static_cast<std::int64_t>(scores.element_size());
  dense_.emplace(heading, std::move(scores));
  dense_order_.push_back(heading);
  for (auto it = dense_order_.begin(); dense_bytes_ > dense_cache_bytes_ && it != dense_order_.end();) {
    if (*it == heading || in_use_.count(*it)) {
      ++it;
      continue;
    }
    const torch::Tensor& old = dense_.at(*it);
    dense_bytes_ -= old.numel() * static_cast<std::int64_t>(old.element_size());
    dense_.erase(*it);
    it = dense_order_.erase(it);
  }
}

torch::Tensor ModelPoseEnergy::DenseScores(double heading_deg) {
  auto it = dense_.find(heading_deg);
  if (it == dense_.end() && model_.template_turn_deg() > 0.0) {
    ScoreHeadingsTurned({heading_deg});
    it = dense_.find(heading_deg);
  }
  if (it == dense_.end()) {
    torch::NoGradGuard no_grad;
    auto scores = model_.ScoreAllPositions(Bev(heading_deg).unsqueeze(0), features_)[0];
    KeepDense(heading_deg, scores.to(torch::kCPU, torch::kFloat32).contiguous());
    it = dense_.find(heading_deg);
  }
  return it->second;
}

const torch::Tensor& ModelPoseEnergy::Bev(double heading_deg) {
  auto it = bevs_.find(heading_deg);
  if (it == bevs_.end()) {
    if (!source_ && renderer_.uses_ground_plane() && !plane_) plane_ = bev::EstimateGroundPlane(cloud_);
    torch::Tensor bev = source_ ? source_(heading_deg)
                                : model::ImageToTensor(renderer_.Render(cloud_, DegToRad(heading_deg),
                                                                        plane_.value_or(bev::GroundPlane{})));
    it = bevs_.emplace(heading_deg, bev.to(model_.device())).first;
  }
  return it->second;
}

std::vector<float> ModelPoseEnergy::operator()(const std::vector<GridPose>& poses) {
  torch::NoGradGuard no_grad;
  const int d = model_.tile_px(), half = d / 2;
  std::vector<float> energies(poses.size());
  if (model_.dense()) {
    in_use_.clear();  // the call's headings stay in the cache while it runs
    for (const GridPose& p : poses) in_use_.insert(p.heading_deg);
    // Every new heading of the call, one tower pass per anchor.
    if (model_.template_turn_deg() > 0.0) ScoreHeadingsTurned({in_use_.begin(), in_use_.end()});
    torch::Tensor s;
    double s_heading = 0.0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (!s.defined() || poses[i].heading_deg != s_heading) {
        s = DenseScores(poses[i].heading_deg);
        s_heading = poses[i].heading_deg;
      }
      const int64_t x = poses[i].x_px - half, y = poses[i].y_px - half;
      ECML_CHECK(x >= 0 && y >= 0 && x < s.size(1) && y < s.size(0), "pose (", poses[i].x_px, ", ",
                 poses[i].y_px, ") outside the dense scores ", s.sizes());
      energies[i] = -s.data_ptr<float>()[y * s.size(1) + x];
    }
    in_use_.clear();
    return energies;
  }
  // Poses of one heading share the BEV and one window.
  std::vector<std::size_t> order(poses.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&poses](std::size_t a, std::size_t b) {
    return poses[a].heading_index < poses[b].heading_index;
  });
  for (std::size_t begin = 0; begin < order.size();) {
    std::size_t end = begin;
    const int heading = poses[order[begin]].heading_index;
    int x0 = poses[order[begin]].x_px, x1 = x0, y0 = poses[order[begin]].y_px, y1 = y0;
    while (end < order.size() && poses[order[end]].heading_index == heading) {
      const GridPose& p = poses[order[end++]];
      x0 = std::min(x0, p.x_px), x1 = std::max(x1, p.x_px);
      y0 = std::min(y0, p.y_px), y1 = std::max(y1, p.y_px);
    }
    // The window holding every tile of the group: top-left corners (x - d/2, y - d/2).
    const int wx = x0 - half, wy = y0 - half;
    const torch::Tensor window =
        map_.narrow(1, wy, y1 - y0 + d).narrow(2, wx, x1 - x0 + d).contiguous();
    auto top_left = torch::empty({static_cast<int64_t>(end - begin), 2}, torch::kInt64);
    auto acc = top_left.accessor<int64_t, 2>();
    for (std::size_t i = begin; i < end; ++i) {
      acc[static_cast<int64_t>(i - begin)][0] = poses[order[i]].x_px - half - wx;
      acc[static_cast<int64_t>(i - begin)][1] = poses[order[i]].y_px - half - wy;
    }
    const torch::Tensor scores =
        model_.ScoreWindow(Bev(poses[order[begin]].heading_deg), window, top_left, batch_size_)
            .to(torch::kCPU, torch::kFloat32)
            .contiguous();
    ECML_CHECK(scores.numel() == static_cast<int64_t>(end - begin), "ScoreWindow returned ",
               scores.numel(), " scores for ", end - begin, " tiles");
    const float* s = scores.data_ptr<float>();
    for (std::size_t i = begin; i < end; ++i) energies[order[i]] = -s[i - begin];
    begin = end;
  }
  return energies;
}

void CheckMapHoldsATile(const geo::SatelliteMap& map, int d) {
  if (map.width() < d || map.height() < d)
    Fail("map ", map.source_path().empty() ? std::string("(in memory)") : map.source_path(), ": ",
         map.width(), " x ", map.height(), " px at ", map.mpp(), " m/px is smaller than one ", d,
         " x ", d, " px tile (", d * map.mpp(), " m)");
}

SearchResult Localize(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                      const geo::SatelliteMap& map, const SearchOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ValidateSearchOptions(options);
  CheckMapHoldsATile(map, model.tile_px());
  const PoseGrid grid(map.width(), map.height(), model.tile_px(), options.headings, options.roi);
  SearchResult result;
  if (model.dense() && options.method == SearchMethod::kExhaustive) {
    // A one-view ensemble at temperature 1 (the model's energies as they are): a large map is
    // scored window by window over crops, its posterior summed as it goes (SearchEnsemble).
    CheckMapResolution(map, renderer);
    EnsemblePoseEnergy energy({{&model, &renderer, 1.0, "the model"}}, cloud, map, options.batch_size);
    result = SearchEnsemble(energy, grid, options);
  } else {
    ModelPoseEnergy energy(model, renderer, cloud, map, options.batch_size);
    result = SearchEnergies([&energy](const std::vector<GridPose>& poses) { return energy(poses); }, grid, options);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

CascadeResult LocalizeCascade(const std::vector<EnsembleMember>& proposal_views, model::EnergyModel& scorer,
                              const bev::BevRenderer& scorer_renderer, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const SearchOptions& options, const CascadeOptions& cascade) {
  const auto start = std::chrono::steady_clock::now();
  ValidateSearchOptions(options);
  ValidateCascadeOptions(cascade);
  CheckEnsembleMembers(proposal_views);
  const EnsembleMember& first = proposal_views.front();
  if (first.model->tile_px() != scorer.tile_px() ||
      std::abs(first.renderer->options().mpp - scorer_renderer.options().mpp) > 1e-9)
    Fail("the cascade's proposal model ", first.name, " (", first.model->tile_px(), " px tiles at ",
         first.renderer->options().mpp, " m/px) and scorer (", scorer.tile_px(), " px at ",
         scorer_renderer.options().mpp, " m/px) must share tile size and resolution");
  CheckMapHoldsATile(map, scorer.tile_px());
  const PoseGrid grid(map.width(), map.height(), scorer.tile_px(), options.headings, options.roi);
  // The map's features and every heading's dense scores are computed inside the proposal stage.
  const auto proposal_start = std::chrono::steady_clock::now();
  ModelPoseEnergy scorer_energy(scorer, scorer_renderer, cloud, map, options.batch_size);  // checks the map first
  EnsemblePoseEnergy proposal_energy(proposal_views, cloud, map, options.batch_size);
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - proposal_start).count();
  CascadeResult out = CascadeEnsemble(
      proposal_energy, [&](const std::vector<GridPose>& p) { return scorer_energy(p); }, grid, options, cascade);
  out.stages.front().seconds += setup_s;
  out.result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

CascadeResult LocalizeCascade(model::EnergyModel& proposal, const bev::BevRenderer& proposal_renderer,
                              model::EnergyModel& scorer, const bev::BevRenderer& scorer_renderer,
                              const PointCloud& cloud, const geo::SatelliteMap& map, const SearchOptions& options,
                              const CascadeOptions& cascade) {
  // The proposal model as a one-view ensemble at temperature 1: its energies as they are, and the
  // coverage at the caller's cascade.proposal_temperature.
  return LocalizeCascade({{&proposal, &proposal_renderer, 1.0, "the proposal model"}}, scorer, scorer_renderer, cloud,
                         map, options, cascade);
}

}  // namespace ecml::localize
