#include "ecml/train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/model/model_file.h"
#include "ecml/train/batch_loader.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/example.h"
#include "ecml/train/expected_tile_loss.h"
#include "ecml/train/normalization.h"

namespace ecml::train {
namespace fs = std::filesystem;
namespace {

std::string CheckpointName(std::int64_t step) {
  std::ostringstream name;
  name << "ckpt_" << std::setw(8) << std::setfill('0') << step << ".ckpt";
  return name.str();
}

std::vector<fs::path> Checkpoints(const std::string& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("ckpt_", 0) == 0 && e.path().extension() == ".ckpt") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Appends JSON lines to OUT/train_log.jsonl.
class JsonlLog {
 public:
  explicit JsonlLog(const std::string& path) : out_(path, std::ios::app) {
    if (!out_) Fail("train log ", path, ": cannot open for writing");
  }
  void Write(const nlohmann::json& line) {
    out_ << line.dump() << "\n";
    out_.flush();
  }

 private:
  std::ofstream out_;
};

nlohmann::json ReportJson(const ValidationReport& r) {
  return {{"frames", r.frames},
          {"mean_error_px", r.mean_error_px},
          {"median_error_px", r.median_error_px},
          {"mean_error_deg", r.mean_error_deg},
          {"mean_random_error_px", r.mean_random_error_px},
          {"loss", r.loss},
          {"ssim", r.ssim},
          {"psnr_db", r.psnr_db},
          {"seconds", r.seconds}};
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

/// The output folder exists (created if needed), is writable and has room for a few
/// checkpoints: found out at start-up, not after hours of training.
void CheckOutputFolder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) Fail("train: output folder ", dir, ": cannot create it (", ec.message(), ")");
  // The checkpoints' own write path (temporary, fsync, rename) on a small probe.
  const fs::path probe = fs::path(dir) / ".ecml-write-test";
  try {
    WriteFileAtomic(probe.string(), std::string(4096, '\0'));
  } catch (const Error& e) {
    Fail("train: output folder ", dir, ": not writable (", e.what(), ")");
  }
  fs::remove(probe, ec);
  const fs::space_info space = fs::space(dir, ec);
  constexpr std::uintmax_t kNeed = std::uintmax_t{64} << 20;  // a few checkpoints of the largest model
  if (!ec && space.available < kNeed)
    Fail("train: output folder ", dir, ": only ", space.available >> 20, " MB free, training needs at least ",
         kNeed >> 20, " MB for its checkpoints");
}

}  // namespace

model::ModelSpec SpecFromConfig(const TrainConfig& config) {
  model::ModelSpec spec;
  spec.arch = config.model.arch;
  try {
    spec.arch_options = nlohmann::json::parse(config.model.arch_options);
  } catch (const nlohmann::json::exception& e) {
    Fail("train config: model.arch_options is not a JSON object (", e.what(), ")");
  }
  spec.tile_px = config.model.tile_px;
  spec.mpp = config.model.mpp;
  spec.bev_channels = config.model.bev_channels;
  spec.height_reference = config.model.height_reference;
  spec.min_height_m = config.model.min_height_m;
  model::ValidateModelSpec(spec, "train config");
  return spec;
}

std::string LatestCheckpoint(const std::string& dir) {
  const auto all = Checkpoints(dir);
  return all.empty() ? std::string() : all.back().string();
}

TrainSummary Train(const TrainConfig& config, const TrainRunOptions& options) {
  ValidateTrainConfig(config);
  if (config.out_dir.empty()) Fail("train: no output folder (--out)");
  if (config.validation.search == "cascade")
    Fail("train: validation.search cascade needs a proposal model: it is for --evaluate-only --proposal-model; "
         "train with exhaustive or two-stage");
  CheckOutputFolder(config.out_dir);
  torch::set_num_threads(config.schedule.threads);
  const torch::Device device(config.schedule.device);
  torch::manual_seed(config.schedule.seed);

  // Data and the model's spec (normalisation from the training data, or from the checkpoint).
  const TrainingData data = LoadTrainingData(config, config.candidates.dense_radius_px);
  std::vector<TrainFrame> val = data.val;
  if (config.validation.frames > 0 && val.size() > static_cast<std::size_t>(config.validation.frames))
    val.resize(static_cast<std::size_t>(config.validation.frames));
  std::optional<LoadedCheckpoint> loaded;
  std::string resume_path;
  if (options.resume) {
    resume_path = LatestCheckpoint(config.out_dir);
    if (resume_path.empty()) Fail("train --resume: no checkpoint (ckpt_*.ckpt) in ", config.out_dir);
    loaded = LoadCheckpoint(resume_path);
  }
  model::ModelSpec spec = loaded ? loaded->spec : SpecFromConfig(config);
  if (!loaded) {
    const Normalization norm = ComputeNormalization(data, config, config.model.norm_frames);
    spec.mean = norm.mean;
    spec.stdev = norm.stdev;
  }
  auto net = model::CreateEnergyNet(spec, device);
  net->set_precision(config.optim.bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32);
  torch::optim::Adam optimizer(net->parameters(),
                               torch::optim::AdamOptions(config.optim.lr).weight_decay(config.optim.weight_decay));
  CheckpointState state;
  state.config = TrainConfigToJson(config);
  state.config_yaml = TrainConfigToYaml(config);
  if (loaded) {
    RestoreCheckpoint(*loaded, *net, optimizer, resume_path);
    state.step = loaded->state.step;
    state.elapsed_s = loaded->state.elapsed_s;
    state.best_val = loaded->state.best_val;
    state.has_best = loaded->state.has_best;
    state.extra = loaded->state.extra;
  }
  net->train(true);

  const ExampleFactory factory(data, config);
  TrainSummary summary;
  summary.steps_per_epoch = factory.steps_per_epoch();
  summary.total_steps = config.schedule.steps > 0 ? config.schedule.steps : config.schedule.epochs * summary.steps_per_epoch;
  summary.start_step = state.step;
  summary.train_frames = static_cast<int>(data.train.size());
  summary.val_frames = static_cast<int>(val.size());
  WriteFileAtomic((fs::path(config.out_dir) / "config.yaml").string(), state.config_yaml);
  JsonlLog log((fs::path(config.out_dir) / "train_log.jsonl").string());
  log.Write({{"type", "start"},
             {"step", state.step},
             {"resumed_from", resume_path},
             {"train_frames", data.train.size()},
             {"val_frames", val.size()},
             {"skipped_near_border", data.skipped_near_border},
             {"steps_per_epoch", summary.steps_per_epoch},
             {"total_steps", summary.total_steps},
             {"parameters", net->parameter_count()},
             {"mean", spec.mean},
             {"stdev", spec.stdev},
             {"config", state.config}});

  auto save_checkpoint = [&] {
    const std::string path = (fs::path(config.out_dir) / CheckpointName(state.step)).string();
    try {
      SaveCheckpoint(path, *net, optimizer, state);  // atomic: a failed write leaves the last one whole
    } catch (const Error& e) {
      const std::string last = LatestCheckpoint(config.out_dir);
      Fail("train: could not write the checkpoint of step ", state.step, " (", e.what(), "; disk full?); the last good "
           "checkpoint is ", last.empty() ? std::string("none") : last, ": free space and continue with --resume");
    }
    auto all = Checkpoints(config.out_dir);
    for (std::size_t i = 0; i + static_cast<std::size_t>(config.schedule.keep_checkpoints) < all.size(); ++i)
      fs::remove(all[i]);
  };
  auto validate = [&](bool with_truth_scores) {
    ValidationReport report = Validate(*net, data, val, config, with_truth_scores, options.progress);
    nlohmann::json line = ReportJson(report);
    line["type"] = "val";
    line["step"] = state.step;
    line["epoch"] = static_cast<double>(state.step) / static_cast<double>(summary.steps_per_epoch);
    line["elapsed_s"] = state.elapsed_s;
    log.Write(line);
    state.extra["history"].push_back(line);
    if (report.frames > 0 && (!state.has_best || report.mean_error_px < state.best_val)) {
      state.best_val = report.mean_error_px;
      state.has_best = true;
      SaveCheckpoint((fs::path(config.out_dir) / "best.ckpt").string(), *net, optimizer, state);
      model::SaveModelFile((fs::path(config.out_dir) / "best.ecml").string(), *net);
    }
    return report;
  };

  const LossOptions loss_options{config.optim.loss, config.optim.score_chunk, config.optim.bf16};
  const auto session_start = std::chrono::steady_clock::now();
  double train_seconds = 0;
  std::int64_t pairs = 0;
  {
    BatchLoader loader([&](std::int64_t s) { return factory.MakeBatch(s); }, state.step, summary.total_steps);
    ProgressBar bar("train", static_cast<std::size_t>(summary.total_steps - state.step), "steps", options.progress);
    while (state.step < summary.total_steps) {
      const Batch batch = loader.Next();
      ECML_CHECK(batch.step == state.step, "batch ", batch.step, " for step ", state.step);
      const auto step_start = std::chrono::steady_clock::now();
      optimizer.zero_grad();
      double loss = 0;
      int step_pairs = 0;
      const double scale = 1.0 / static_cast<double>(batch.examples.size());
      try {
        for (const Example& ex : batch.examples) {
          const ExampleLoss l = AccumulateExampleGradient(*net, ex, loss_options, scale);
          loss += l.loss * scale;
          step_pairs += l.pairs;
        }
        if (options.loss_hook) options.loss_hook(state.step, loss);
        if (!std::isfinite(loss)) Fail("the loss is not finite (", loss, "); lower --lr?");
      } catch (const Error& e) {
        // Stop before the optimiser step: the weights and the last checkpoint stay good.
        std::string frames;
        for (const Example& ex : batch.examples) frames += (frames.empty() ? "" : ", ") + ex.scan_path;
        const std::string last = LatestCheckpoint(config.out_dir);
        Fail("train: step ", state.step + 1, " (frames ", frames, "): ", e.what(), "; stopped, the last good checkpoint is ",
             last.empty() ? std::string("none (no step was saved)") : last);
      }
      optimizer.step();
      const double dt = Seconds(step_start);
      train_seconds += dt;
      pairs += step_pairs;
      state.elapsed_s += dt;
      ++state.step;
      const double rate = static_cast<double>(pairs) / std::max(1e-9, train_seconds);
      if (state.step % config.schedule.log_every == 0)
        log.Write({{"type", "step"},
                   {"step", state.step},
                   {"epoch", static_cast<double>(state.step) / static_cast<double>(summary.steps_per_epoch)},
                   {"loss", loss},
                   {"pairs", step_pairs},
                   {"step_s", dt},
                   {"pairs_per_s", rate},
                   {"elapsed_s", state.elapsed_s}});
      std::ostringstream status;
      status << std::fixed << std::setprecision(4) << "loss " << loss << std::setprecision(1) << " | " << rate
             << " pairs/s | epoch " << (state.step - 1) / summary.steps_per_epoch + 1;
      bar.Advance(1, status.str());
      const bool epoch_end = state.step % summary.steps_per_epoch == 0;
      const bool out_of_time = config.schedule.time_limit_min > 0 &&
                               Seconds(session_start) > 60.0 * config.schedule.time_limit_min;
      const bool val_due = config.schedule.val_every > 0 ? state.step % config.schedule.val_every == 0 : epoch_end;
      if (val_due && !val.empty() && state.step < summary.total_steps) {
        validate(false);
      }
      if (epoch_end || out_of_time || state.step % config.schedule.checkpoint_every == 0 ||
          state.step == summary.total_steps)
        save_checkpoint();
      if (out_of_time) {
        summary.stopped_by_time_limit = true;
        break;
      }
    }
    bar.Finish();
  }
  summary.steps_done = state.step - summary.start_step;
  summary.seconds = train_seconds;
  summary.pairs_per_second = static_cast<double>(pairs) / std::max(1e-9, train_seconds);
  summary.seconds_per_epoch = summary.steps_done > 0 ? train_seconds / static_cast<double>(summary.steps_done) *
                                                           static_cast<double>(summary.steps_per_epoch)
                                                     : 0.0;

  // Final validation, the posterior temperature (maximum likelihood on held-out frames), model file.
  if (options.final_validation && !val.empty()) {
    summary.final_validation = validate(true);
    summary.temperature = FitTemperatureMl(summary.final_validation.outcomes);
    log.Write({{"type", "temperature"}, {"step", state.step}, {"temperature", summary.temperature}});
  }
  net->mutable_spec().temperature = summary.temperature;
  net->mutable_spec().info = {{"trained_steps", state.step},
                              {"train_frames", data.train.size()},
                              {"train_seconds", state.elapsed_s},
                              {"command", options.command_line},
                              {"config", state.config},
                              {"validation", ReportJson(summary.final_validation)}};
  summary.model_path = (fs::path(config.out_dir) / "model.ecml").string();
  model::SaveModelFile(summary.model_path, *net);
  save_checkpoint();
  log.Write({{"type", "end"},
             {"step", state.step},
             {"session_train_s", summary.seconds},
             {"pairs_per_s", summary.pairs_per_second},
             {"seconds_per_epoch", summary.seconds_per_epoch},
             {"stopped_by_time_limit", summary.stopped_by_time_limit},
             {"model", summary.model_path}});
  return summary;
}

}  // namespace ecml::train
