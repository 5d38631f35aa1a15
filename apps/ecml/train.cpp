/// `ecml train`: self-supervised training of an energy model on KITTI raw drives and their
/// satellite maps (paper Sec. III-C); `--evaluate-only` measures a model under the paper protocol.
#include <algorithm>
#include <cstdio>
#include <functional>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>
#include <type_traits>

#include "command.h"
#include "train_args.h"
#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "ecml/core/subprocess.h"
#include "ecml/protocol/places.h"
#include "ecml/train/distributed.h"
#include "ecml/train/evaluate.h"
#include "ecml/train/trainer.h"

namespace ecml::app {
namespace {


/// The --evaluate-only summary line: the paper protocol's numbers against the random baseline.
void PrintEvaluation(const std::string& model, const nlohmann::json& r) {
  char calibration[64] = "none";
  if (!r["confident_within_10_px"].is_null())
    std::snprintf(calibration, sizeof calibration, "%.0f%%", 100.0 * r["confident_within_10_px"].get<double>());
  std::printf("%s: %d waypoints, %d-px maps, heading noise ±%.0f deg: mean error %.2f px (%.1f m; |x| %.2f, |y| %.2f), "
              "median %.2f px, within 5 / 10 px %.0f%% / %.0f%%, heading %.2f deg; random %.2f px; "
              "confidence %.2f mean, %d fixes >= %.1f (%s of them within 10 px); %.1f s per query\n",
              model.c_str(), r["waypoints"].get<int>(), r["map_px"].get<int>(), r["heading_noise_deg"].get<double>(),
              r["mean_error_px"].get<double>(), r["mean_error_m"].get<double>(), r["mean_error_x_px"].get<double>(),
              r["mean_error_y_px"].get<double>(), r["median_error_px"].get<double>(),
              100.0 * r["within_5_px"].get<double>(), 100.0 * r["within_10_px"].get<double>(),
              r["mean_error_deg"].get<double>(), r["mean_random_error_px"].get<double>(),
              r["mean_confidence"].get<double>(), r["confident_count"].get<int>(), r["confident_at"].get<double>(),
              calibration, r["median_seconds_per_query"].get<double>());
}

/// torchrun's environment, then the flags given on the command line.
train::DistOptions GroupOptions(const TrainArgs& a) {
  train::DistOptions o = train::DistOptionsFromEnvironment();
  if (a.rank_flag->count() > 0) o.rank = a.dist.rank;
  if (a.world_flag->count() > 0) o.world_size = a.dist.world_size;
  if (a.local_rank_flag->count() > 0) o.local_rank = a.dist.local_rank;
  if (a.addr_flag->count() > 0) o.master_addr = a.dist.master_addr;
  if (a.port_flag->count() > 0) o.master_port = a.dist.master_port;
  o.timeout_s = a.dist.timeout_s;
  train::ValidateDistOptions(o);
  return o;
}

/// `--nproc N`: this command line N times, minus --nproc, as ranks 0..N-1 of a local group
/// (torchrun's variables, a free port on 127.0.0.1); fails when any rank fails.
void LaunchLocalRanks(const TrainArgs& a) {
  if (a.rank_flag->count() > 0 || a.world_flag->count() > 0 || a.local_rank_flag->count() > 0)
    Fail("--nproc starts its own ranks: give it without --rank, --world-size or --local-rank");
  std::vector<std::string> args = RawArguments();
  std::vector<std::string> child{SelfExecutable()};
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (args[i] == "--nproc") {
      ++i;
      continue;
    }
    if (args[i].rfind("--nproc=", 0) == 0) continue;
    child.push_back(args[i]);
  }
  if (a.threads_flag->count() == 0) {  // share the cores instead of oversubscribing them
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    child.push_back("--threads");
    child.push_back(std::to_string(std::max(1u, cores / static_cast<unsigned>(a.nproc))));
  }
  const std::string addr = a.addr_flag->count() > 0 ? a.dist.master_addr : "127.0.0.1";
  const int port = a.port_flag->count() > 0 ? a.dist.master_port : train::FreeTcpPort();
  std::vector<pid_t> ranks;
  for (int r = 0; r < a.nproc; ++r)
    ranks.push_back(SpawnProcess(child, {{"RANK", std::to_string(r)},
                                         {"WORLD_SIZE", std::to_string(a.nproc)},
                                         {"LOCAL_RANK", std::to_string(r)},
                                         {"MASTER_ADDR", addr},
                                         {"MASTER_PORT", std::to_string(port)}}));
  int failed = 0;
  for (int r = 0; r < a.nproc; ++r) {
    const int status = WaitProcess(ranks[static_cast<std::size_t>(r)]);
    if (status != 0) {
      std::fprintf(stderr, "ecml train --nproc: rank %d %s %d\n", r, status < 0 ? "was killed by signal" : "exited with status",
                   status < 0 ? -status : status);
      if (failed == 0) failed = status < 0 ? 1 : status;
    }
  }
  if (failed != 0) throw ExitStatus{failed};
}

/// --protocol FILE --fold NAME: the fold's training places, prepared (before any rank starts).
std::vector<train::DriveSource> FoldSources(const TrainArgs& a) {
  if (a.protocol.file.empty() != a.fold.empty()) Fail("--protocol and --fold go together");
  if (a.adapt && a.fold.empty()) Fail("--adapt needs --protocol and --fold");
  if (a.protocol.file.empty()) return {};
  const protocol::ProtocolSpec spec = LoadProtocolArgs(a.protocol);
  const protocol::Fold& fold = spec.fold(a.fold);
  const std::vector<std::string>& places = a.adapt ? fold.adapt : fold.train;
  if (places.empty())
    Fail("--fold ", a.fold, ": the protocol gives it no ", a.adapt ? "adaptation" : "training", " places");
  std::vector<train::DriveSource> sources;
  for (const std::string& place : places) {
    const auto more = protocol::PreparePlace(spec, place, !a.no_progress);
    sources.insert(sources.end(), more.begin(), more.end());
  }
  return sources;
}

void Run(TrainArgs& a) {
  const std::vector<train::DriveSource> fold_sources = FoldSources(a);
  if (a.nproc > 1 && a.evaluate_model.empty()) {
    LaunchLocalRanks(a);
    return;
  }
  train::TrainConfig config;
  if (!a.config_file.empty()) config = train::LoadTrainConfig(a.config_file, config);
  for (auto& [option, apply] : a.overrides)
    if (option->count() > 0) apply(config);
  auto sources = train::ResolveSources(a.drives, a.map, a.data_dirs, a.routes);
  sources.insert(sources.end(), fold_sources.begin(), fold_sources.end());
  if (!sources.empty()) config.data.sources = sources;
  if (!a.out.empty()) config.out_dir = a.out;
  train::ValidateTrainConfig(config);

  if (!a.evaluate_model.empty()) {
    train::EvaluateOptions options;
    options.model_path = a.evaluate_model;
    options.waypoints = a.waypoints;
    options.progress = !a.no_progress;
    options.proposal_model_path = a.proposal_model;
    options.proposal_ensemble_paths = a.proposal_ensemble_with;
    options.proposal_test_time_turns = a.proposal_test_time_turns;
    options.ensemble_paths = a.ensemble_with;
    options.cascade = a.cascade;
    const nlohmann::json result = train::EvaluateModel(config, options);
    PrintEvaluation(a.evaluate_model, result);
    if (!a.evaluate_json.empty()) WriteFileAtomic(a.evaluate_json, result.dump(2) + "\n");
    return;
  }
  if (config.out_dir.empty()) Fail("--out is required");
  train::TrainRunOptions options;
  options.resume = a.resume;
  options.init_from = a.init_from;
  options.progress = !a.no_progress;
  options.command_line = a.command_line;
  options.dist = GroupOptions(a);
  const train::TrainSummary s = train::Train(config, options);
  if (s.rank != 0) return;  // rank 0 reports for the group
  if (s.world_size > 1) std::printf("group of %d ranks: ", s.world_size);
  std::printf("trained steps %lld..%lld of %lld (%lld per epoch) on %d frames, %d held out: %.1f s, "
              "%.1f pairs/s, %.1f s per epoch%s\n",
              static_cast<long long>(s.start_step), static_cast<long long>(s.start_step + s.steps_done),
              static_cast<long long>(s.total_steps), static_cast<long long>(s.steps_per_epoch), s.train_frames,
              s.val_frames, s.seconds, s.pairs_per_second, s.seconds_per_epoch,
              s.stopped_by_time_limit ? " (stopped by --time-limit-min; continue with --resume)" : "");
  if (s.final_validation.frames > 0)
    std::printf("validation: mean error %.2f px, median %.2f px, heading %.2f deg (random %.2f px); "
                "SSIM %.3f, PSNR %.2f dB; temperature %.4g\n",
                s.final_validation.mean_error_px, s.final_validation.median_error_px, s.final_validation.mean_error_deg,
                s.final_validation.mean_random_error_px, s.final_validation.ssim, s.final_validation.psnr_db,
                s.temperature);
  std::printf("model: %s\n", s.model_path.c_str());
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* cmd = root.add_subcommand(
      "train",
      "Train an energy model (ECML-CT, ECML-CNN) on KITTI raw drives and georeferenced satellite maps "
      "(self-supervised, paper Sec. III-C). Data: --drive DRIVE with --map MAP, --drive DRIVE@MAP for "
      "several maps, or --data SIMOUT for an `ecml simulate` output folder (all drive_* in it, with its "
      "map.tif); all may repeat. Writes OUT/model.ecml, OUT/best.ecml, OUT/ckpt_*.ckpt, OUT/config.yaml "
      "and OUT/train_log.jsonl. Defaults come from --config FILE (YAML, groups data/model/candidates/"
      "augment/optim/schedule/validation as in OUT/config.yaml); flags override it.");
  AddTrainFlags(cmd, a.get());
  cmd->callback([a, cmd] {
    std::ostringstream line;
    line << "ecml train";
    for (const auto* o : cmd->get_options())
      for (const auto& r : o->results()) line << " " << o->get_name() << " " << r;
    a->command_line = line.str();
    Run(*a);
  });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
