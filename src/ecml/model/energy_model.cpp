#include "ecml/model/energy_model.h"

#include <algorithm>

#include "ecml/core/error.h"
#include "ecml/model/window_tiles.h"

namespace ecml::model {

torch::Tensor EnergyModel::ScoreWindow(const torch::Tensor& lidar, const torch::Tensor& window,
                                       const torch::Tensor& top_left, int batch) {
  TORCH_CHECK(lidar.dim() == 3 && window.dim() == 3 && window.size(0) == 3,
              "ScoreWindow: lidar [Cl, d, d] and window [3, H, W] expected, got ", lidar.sizes(),
              " and ", window.sizes());
  TORCH_CHECK(batch > 0, "ScoreWindow: batch must be > 0");
  const int64_t n = top_left.size(0), d = tile_px();
  auto lidar_d = lidar.to(device());
  auto window_d = window.to(device());
  std::vector<torch::Tensor> scores;
  for (int64_t begin = 0; begin < n; begin += batch) {
    const int64_t count = std::min<int64_t>(batch, n - begin);
    auto tiles = CropTiles(window_d, TopLeftChunk(top_left, begin, count, device()), d);
    scores.push_back(Score(lidar_d.unsqueeze(0).expand({count, -1, -1, -1}), tiles));
  }
  if (scores.empty()) return torch::empty({0}, window_d.options());
  return torch::cat(scores);
}

torch::Tensor EnergyModel::MapFeatures(const torch::Tensor&) {
  Fail("this energy model is not dense: it scores tiles, not whole maps");
}

torch::Tensor EnergyModel::ScoreAllPositions(const torch::Tensor&, const torch::Tensor&) {
  Fail("this energy model is not dense: it scores tiles, not whole maps");
}

torch::Tensor EnergyModel::TurnableTemplate(const torch::Tensor&) {
  Fail("this energy model does not turn lidar templates (template_turn_deg() is 0)");
}

torch::Tensor EnergyModel::ScoreTurnedTemplate(const torch::Tensor&, const std::vector<double>&, const torch::Tensor&) {
  Fail("this energy model does not turn lidar templates (template_turn_deg() is 0)");
}

}  // namespace ecml::model
