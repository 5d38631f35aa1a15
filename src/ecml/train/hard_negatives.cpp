#include "ecml/train/hard_negatives.h"

#include <algorithm>
#include <limits>
#include <map>

#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/progress.h"
#include "ecml/model/image_tensor.h"

namespace ecml::train {

nlohmann::json MinedNegatives::ToJson() const {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& centres : per_frame) {
    nlohmann::json flat = nlohmann::json::array();
    for (const auto& c : centres) {
      flat.push_back(c.cx);
      flat.push_back(c.cy);
    }
    frames.push_back(std::move(flat));
  }
  return {{"step", step}, {"frames", std::move(frames)}};
}

MinedNegatives MinedNegatives::FromJson(const nlohmann::json& j, std::size_t frames, const std::string& source) {
  const auto bad = [&](const std::string& why) { Fail(source, ": mined negatives: ", why); };
  if (!j.is_object() || !j.contains("step") || !j["step"].is_number_integer() || !j.contains("frames") ||
      !j["frames"].is_array())
    bad("expected {\"step\": N, \"frames\": [...]}");
  MinedNegatives m;
  m.step = j["step"].get<std::int64_t>();
  if (m.step < 0) bad("step " + std::to_string(m.step) + " is negative");
  if (j["frames"].size() != frames)
    bad("they are for " + std::to_string(j["frames"].size()) + " training frames, this run has " +
        std::to_string(frames));
  m.per_frame.resize(frames);
  for (std::size_t f = 0; f < frames; ++f) {
    const nlohmann::json& flat = j["frames"][f];
    if (!flat.is_array() || flat.size() % 2 != 0) bad("frame " + std::to_string(f) + " is not a list of (x, y) pairs");
    for (std::size_t i = 0; i < flat.size(); i += 2) {
      if (!flat[i].is_number_integer() || !flat[i + 1].is_number_integer())
        bad("frame " + std::to_string(f) + " holds a non-integer centre");
      m.per_frame[f].push_back({flat[i].get<int>(), flat[i + 1].get<int>()});
    }
  }
  return m;
}

std::vector<CandidateSet::Centre> PeakCentres(const torch::Tensor& scores, int tile_px, int truth_cx, int truth_cy,
                                              int min_distance_px, int separation_px, int count) {
  ECML_CHECK(scores.dim() == 2, "scores ", scores.sizes(), ": [H', W'] expected");
  ECML_CHECK(separation_px >= 0 && count >= 0, "separation ", separation_px, ", count ", count);
  torch::Tensor s = scores.to(torch::kCPU, torch::kFloat32).clone().contiguous();
  const int64_t h = s.size(0), w = s.size(1);
  const int half = tile_px / 2;
  const float lowest = -std::numeric_limits<float>::infinity();
  // The truth's neighbourhood: centres within min_distance_px - 1 of it are no negatives.
  {
    const int64_t x0 = std::max<int64_t>(0, truth_cx - half - (min_distance_px - 1));
    const int64_t x1 = std::min<int64_t>(w, truth_cx - half + min_distance_px);
    const int64_t y0 = std::max<int64_t>(0, truth_cy - half - (min_distance_px - 1));
    const int64_t y1 = std::min<int64_t>(h, truth_cy - half + min_distance_px);
    if (x0 < x1 && y0 < y1) s.slice(0, y0, y1).slice(1, x0, x1).fill_(lowest);
  }
  std::vector<CandidateSet::Centre> peaks;
  for (int k = 0; k < count; ++k) {
    const int64_t i = s.argmax().item<int64_t>();
    const float best = s.view({-1})[i].item<float>();
    if (!(best > lowest)) break;  // nothing left (or only NaN)
    const int64_t y = i / w, x = i % w;
    peaks.push_back({static_cast<int>(x) + half, static_cast<int>(y) + half});
    const int64_t r = separation_px;
    s.slice(0, std::max<int64_t>(0, y - r + 1), std::min<int64_t>(h, y + r))
        .slice(1, std::max<int64_t>(0, x - r + 1), std::min<int64_t>(w, x + r))
        .fill_(lowest);
    s.view({-1})[i] = lowest;  // separation 0 still takes each position once
  }
  return peaks;
}

MinedNegatives MineHardNegatives(model::EnergyNet& net, const TrainingData& data, const TrainConfig& config,
                                 std::int64_t step, bool progress) {
  if (!net.dense())
    Fail("candidates.mined: mining hard negatives scores every position of a map at once, which needs a dense model "
         "(model.arch siamese); ", config.model.arch, " is not");
  const auto& c = config.candidates;
  const int d = net.tile_px();
  const int min_distance = std::max(c.random_min_distance_px, c.dense_radius_px + 1);
  const bev::BevRenderer renderer(BevOptionsFromConfig(config));
  MinedNegatives mined;
  mined.step = step;
  mined.per_frame.resize(data.train.size());
  // Frames grouped by map, so that each map's features are computed once per pass.
  std::map<int, std::vector<std::size_t>> by_map;
  for (std::size_t f = 0; f < data.train.size(); ++f) by_map[data.train[f].map_index].push_back(f);
  const bool was_training = net.is_training();
  net.train(false);
  torch::NoGradGuard no_grad;
  ProgressBar bar("mine", data.train.size(), "frames", progress);
  int without_points = 0;
  for (const auto& [map_index, frames] : by_map) {
    const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(map_index)];
    const torch::Tensor features = net.MapFeatures(model::ImageToTensor(map.rgb()).to(net.device()));
    for (std::size_t f : frames) {
      const TrainFrame& frame = data.train[f];
      torch::Tensor lidar;
      try {
        lidar = model::ImageToTensor(RenderFrameBev(frame, renderer, 0.0)).to(net.device());
      } catch (const Error&) {
        ++without_points;  // no point above the height threshold: the example is skipped in training too
        bar.Advance(1);
        continue;
      }
      const torch::Tensor scores = net.ScoreAllPositions(lidar.unsqueeze(0), features)[0];
      mined.per_frame[f] = PeakCentres(scores, d, frame.cx, frame.cy, min_distance, c.mine_separation_px, c.mine_pool);
      bar.Advance(1);
    }
  }
  bar.Finish();
  net.train(was_training);
  if (without_points > 0) log::Warn("mining hard negatives: ", without_points, " frames without BEV points got none");
  return mined;
}

}  // namespace ecml::train
