#include "ecml/train/evaluate.h"

#include <algorithm>

#include "ecml/core/error.h"
#include "ecml/model/compute.h"
#include "ecml/model/model_file.h"

namespace ecml::train {

nlohmann::json EvaluateModel(const TrainConfig& config_in, const EvaluateOptions& options, ValidationReport* out) {
  model::SetComputeThreads(config_in.schedule.threads);
  const torch::Device device(config_in.schedule.device);
  auto net = model::LoadModelFile(options.model_path, device);
  TrainConfig config = config_in;
  // optim.bf16: the search runs under bf16 autocast, as training's candidate passes do (fp32
  // where bf16 would be emulated; the report's "bf16" says which ran).
  config.optim.bf16 = model::Bf16WhereNative(config.optim.bf16, device, "optim.bf16");
  net->set_precision(config.optim.bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32);
  // The data must be read as the model sees it.
  static_cast<model::NetworkSpec&>(config.model) = net->spec();
  config.data.val_fraction = 0;
  // Frames must fit a whole validation map around them.
  const int margin = std::max(config.candidates.dense_radius_px, (config.validation.map_px - config.model.tile_px) / 2);
  TrainingData data = LoadTrainingData(config, margin);
  std::vector<TrainFrame> frames;
  const std::size_t n = std::min<std::size_t>(data.train.size(), static_cast<std::size_t>(std::max(1, options.waypoints)));
  for (std::size_t k = 0; k < n; ++k) frames.push_back(data.train[k * data.train.size() / n]);
  // A dense model that proposes for the cascade, on the evaluated model's tiles; `field` names it.
  const auto load_proposal = [&](const std::string& path, const std::string& field) {
    auto p = model::LoadModelFile(path, device);
    if (!p->dense())
      Fail(field, " ", path, ": a ", p->spec().arch,
           " model; the cascade's proposals need a dense one (arch siamese or rsl)");
    if (p->tile_px() != net->tile_px() || p->spec().mpp != net->spec().mpp)
      Fail(field, " ", path, ": its tiles (", p->tile_px(), " px at ", p->spec().mpp, " m/px) are not the model's (",
           net->tile_px(), " px at ", net->spec().mpp, " m/px)");
    p->train(false);
    return p;
  };
  CascadeProposal proposal;
  std::vector<std::shared_ptr<model::EnergyNet>> proposal_nets;  // keeps `proposal`'s models alive
  if (config.validation.search == ValidationSearch::kCascade) {
    if (options.proposal_model_path.empty())
      Fail("`validation.search` cascade needs `proposal_model` (a dense model: arch siamese or rsl)");
    proposal_nets.push_back(load_proposal(options.proposal_model_path, "`proposal_model`"));
    proposal.net = proposal_nets.back().get();
    proposal.options = options.cascade;
    proposal.test_time_turns = options.proposal_test_time_turns;
    for (const std::string& path : options.proposal_ensemble_paths) {
      proposal_nets.push_back(load_proposal(path, "`proposal_ensemble_paths`"));
      proposal.pooled_with.push_back(proposal_nets.back().get());
    }
  } else if (!options.proposal_ensemble_paths.empty()) {
    Fail("`proposal_ensemble_paths` ", options.proposal_ensemble_paths.front(),
         ": proposals are for `validation.search` cascade");
  }
  std::vector<std::shared_ptr<model::EnergyNet>> members;
  EnsembleMembers ensemble;
  for (const std::string& path : options.ensemble_paths) {
    if (config.validation.search == ValidationSearch::kCascade)
      Fail("`ensemble_paths` ", path, ": an ensemble is searched exhaustively or in two stages, not as the cascade's scorer");
    auto member = model::LoadModelFile(path, device);
    if (member->tile_px() != net->tile_px() || member->spec().mpp != net->spec().mpp)
      Fail("`ensemble_paths` ", path, ": its tiles (", member->tile_px(), " px at ", member->spec().mpp,
           " m/px) are not the evaluated model's (", net->tile_px(), " px at ", net->spec().mpp,
           " m/px): an ensemble's members score the same poses on the same map pixels");
    member->set_precision(net->precision());
    member->train(false);
    ensemble.push_back(member.get());
    members.push_back(std::move(member));
  }
  ValidationReport report = Validate(*net, data, frames, config, false, options.progress, /*with_objective=*/false,
                                     &proposal, ensemble.empty() ? nullptr : &ensemble);
  nlohmann::json j = {{"model", options.model_path},
                      {"waypoints", report.frames},
                      {"skipped", report.skipped},
                      {"map_px", config.validation.map_px},
                      {"heading_noise_deg", config.validation.heading_noise_deg},
                      {"search", NameOf(config.validation.search)},
                      {"proposal_model", options.proposal_model_path.empty() ? nlohmann::json(nullptr)
                                                                            : nlohmann::json(options.proposal_model_path)},
                      {"proposal_ensemble_with", options.proposal_ensemble_paths},
                      {"proposal_test_time_turns", options.proposal_test_time_turns},
                      {"ensemble_with", options.ensemble_paths},
                      {"test_time_turns", config.validation.test_time_turns},
                      {"test_time_mirror", config.validation.test_time_mirror},
                      {"template_turn_deg", config.validation.template_turn_deg},
                      {"bf16", config.optim.bf16},
                      {"mean_error_px", report.mean_error_px},
                      {"median_error_px", report.median_error_px},
                      {"mean_error_m", report.mean_error_px * config.model.mpp},
                      {"mean_error_deg", report.mean_error_deg},
                      {"mean_random_error_px", report.mean_random_error_px},
                      {"seconds", report.seconds},
                      {"mean_error_x_px", report.mean_error_x_px},
                      {"mean_error_y_px", report.mean_error_y_px},
                      {"median_error_deg", report.median_error_deg},
                      {"within_3_px", report.within_3_px},
                      {"within_5_px", report.within_5_px},
                      {"within_10_px", report.within_10_px},
                      {"temperature", net->spec().temperature},
                      {"mean_confidence", report.mean_confidence},
                      {"confident_at", kConfidentAt},
                      {"confident_count", report.confident_count},
                      {"confident_within_10_px", nullptr},
                      {"median_seconds_per_query", report.median_seconds_per_query}};
  if (report.confident_count > 0) j["confident_within_10_px"] = report.confident_within_10_px;
  nlohmann::json per = nlohmann::json::array();
  for (std::size_t i = 0; i < report.outcomes.size(); ++i) {
    const LocalizationOutcome& o = report.outcomes[i];
    per.push_back({{"scan", o.scan_path},
                   {"error_px", o.error_px},
                   {"error_deg", o.error_deg},
                   {"map_px", o.map_px},
                   {"x_px", o.x_px},
                   {"y_px", o.y_px},
                   {"truth_x_px", o.truth_x_px},
                   {"truth_y_px", o.truth_y_px},
                   {"error_x_px", o.error_x_px},
                   {"error_y_px", o.error_y_px},
                   {"confidence", o.confidence},
                   {"seconds", o.seconds}});
  }
  j["frames"] = per;
  if (out) *out = std::move(report);
  return j;
}

}  // namespace ecml::train
