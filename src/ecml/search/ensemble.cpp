#include "ecml/search/ensemble.h"

#include <chrono>
#include <cmath>

#include "ecml/core/error.h"
#include "ecml/search/pose_grid.h"

namespace ecml::search {

void CheckEnsembleMembers(const std::vector<EnsembleMember>& members) {
  if (members.empty()) Fail("an ensemble needs at least one model");
  const EnsembleMember& first = members.front();
  for (const EnsembleMember& m : members) {
    ECML_CHECK(m.model && m.renderer, "ensemble member ", m.name, " without a model or renderer");
    if (!(m.temperature > 0) || !std::isfinite(m.temperature))
      Fail("ensemble member ", m.name, ": temperature ", m.temperature, " (must be > 0)");
    const double mpp = m.renderer->options().mpp, first_mpp = first.renderer->options().mpp;
    if (m.model->tile_px() != first.model->tile_px() || std::abs(mpp - first_mpp) > 1e-9 * first_mpp)
      Fail("ensemble member ", m.name, ": its tiles (", m.model->tile_px(), " px at ", mpp,
           " m/px) are not those of ", first.name, " (", first.model->tile_px(), " px at ", first_mpp,
           " m/px): an ensemble's members score the same poses on the same map pixels");
  }
}

namespace {

std::vector<float> Scales(const std::vector<EnsembleMember>& members) {
  CheckEnsembleMembers(members);
  std::vector<float> scale;
  for (const EnsembleMember& m : members)
    scale.push_back(static_cast<float>(1.0 / (static_cast<double>(members.size()) * m.temperature)));
  return scale;
}

}  // namespace

EnsemblePoseEnergy::EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                                       const torch::Tensor& rgb, int batch_size)
    : scale_(Scales(members)) {
  for (const EnsembleMember& m : members)
    energies_.push_back(std::make_unique<ModelPoseEnergy>(*m.model, *m.renderer, cloud, rgb, batch_size));
}

EnsemblePoseEnergy::EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                                       const geo::SatelliteMap& map, int batch_size)
    : scale_(Scales(members)) {
  for (const EnsembleMember& m : members)
    energies_.push_back(std::make_unique<ModelPoseEnergy>(*m.model, *m.renderer, cloud, map, batch_size));
}

std::vector<float> EnsemblePoseEnergy::operator()(const std::vector<GridPose>& poses) {
  std::vector<float> pooled(poses.size(), 0.0f);
  for (std::size_t k = 0; k < energies_.size(); ++k) {
    const std::vector<float> e = (*energies_[k])(poses);
    for (std::size_t i = 0; i < pooled.size(); ++i) pooled[i] += e[i] * scale_[k];
  }
  return pooled;
}

SearchResult LocalizeEnsemble(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const SearchOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ValidateSearchOptions(options);
  CheckEnsembleMembers(members);
  const int d = members.front().model->tile_px();
  CheckMapHoldsATile(map, d);
  const PoseGrid grid(map.width(), map.height(), d, options.headings, options.roi);
  EnsemblePoseEnergy energy(members, cloud, map, options.batch_size);
  SearchResult result = SearchEnergies(
      [&energy](const std::vector<GridPose>& poses) { return energy(poses); }, grid, options);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ecml::search
