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
#include "ecml/core/log.h"
#include "ecml/core/progress.h"
#include "ecml/model/model_file.h"
#include "ecml/train/batch_loader.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/hard_negatives.h"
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

/// The ranks of a group must train on the same data with the same hyper-parameters (paths,
/// threads and the output folder may differ from host to host).
void CheckSameRun(ProcessGroup& group, const TrainConfig& config, const TrainingData& data) {
  TrainConfig comparable = config;
  comparable.out_dir.clear();
  comparable.data.sources.clear();
  comparable.schedule.threads = 0;
  comparable.schedule.device.clear();
  std::uint64_t frames = 1469598103934665603ull;  // FNV-1a over the frames' maps and tile centres
  for (const TrainFrame& f : data.train)
    for (const int v : {f.map_index, f.cx, f.cy}) {
      frames ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(v));
      frames *= 1099511628211ull;
    }
  const nlohmann::json mine = {{"config", TrainConfigToJson(comparable)},
                               {"train_frames", data.train.size()},
                               {"frames_hash", std::to_string(frames)}};
  const nlohmann::json theirs = nlohmann::json::parse(group.ShareFromRoot("run", mine.dump()));
  if (theirs["train_frames"] != mine["train_frames"] || theirs["frames_hash"] != mine["frames_hash"])
    Fail("distributed training, rank ", group.rank(), ": its training data (", data.train.size(),
         " frames) differ from rank 0's (", theirs["train_frames"].get<std::size_t>(),
         " frames, or other positions): every rank must read the same drives and maps");
  if (theirs["config"] != mine["config"])
    Fail("distributed training, rank ", group.rank(), ": its training config differs from rank 0's (",
         nlohmann::json::diff(theirs["config"], mine["config"]).dump(), "): start every rank with the same options");
}

/// The gradients summed over the group (each example's loss is already scaled by the group's
/// batch size, so the sum is the mean over the group's batch). Parameters that got no gradient
/// on a rank take part as zeros, so that every rank sends the same buckets.
void AllReduceGradients(ProcessGroup& group, model::EnergyNet& net) {
  std::vector<torch::Tensor> grads;
  for (torch::Tensor& p : net.parameters()) {
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad());
  }
  group.AllReduceSum(grads);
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

namespace {

/// The model file of --init-from, checked against the config's spec: the same architecture
/// (options included) and the same input, so that its weights and normalisation fit.
std::shared_ptr<model::EnergyNet> LoadInitModel(const std::string& path, const model::ModelSpec& want,
                                                torch::Device device) {
  auto net = model::LoadModelFile(path, device);
  // The BEV's height threshold may change (the weights fit either: the model learns the new
  // input from them); everything that shapes the weights or the pixels may not.
  model::ModelSpec same_threshold = want;
  same_threshold.height_reference = net->spec().height_reference;
  same_threshold.min_height_m = net->spec().min_height_m;
  const std::string difference = model::NetworkDifference(net->spec(), same_threshold);
  if (!difference.empty())
    Fail("train: `init_from` ", path, ": the model file and the config differ in ", difference,
         " (train with the model's settings, or without `init_from`)");
  return net;
}

/// The learning rate of optimiser step `step` (0-based) of `total`.
double LearningRate(const TrainConfig::Optim& optim, std::int64_t step, std::int64_t total) {
  if (optim.lr_schedule != "cosine" || total <= 1) return optim.lr;
  const double t = std::clamp(static_cast<double>(step) / static_cast<double>(total - 1), 0.0, 1.0);
  return optim.lr_min + (optim.lr - optim.lr_min) * 0.5 * (1.0 + std::cos(M_PI * t));
}

void SetLearningRate(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

}  // namespace

TrainSummary Train(const TrainConfig& config, const TrainRunOptions& options) {
  ValidateTrainConfig(config);
  if (config.out_dir.empty()) Fail("train: no output folder (`out_dir`)");
  if (config.validation.search == "cascade")
    Fail("train: `validation.search` cascade needs a proposal model: it is for evaluating a model "
         "(`proposal_model`); train with exhaustive or two-stage");
  // The group first, so that a misconfigured one fails before minutes of data loading.
  std::unique_ptr<ProcessGroup> group;
  if (options.dist.distributed()) group = std::make_unique<ProcessGroup>(options.dist);
  const bool root = !group || group->root();
  if (group && config.optim.batch_frames < group->size())
    Fail("train: `optim.batch_frames` is ", config.optim.batch_frames, " but the group has ", group->size(),
         " ranks: each rank needs at least one frame per step");
  if (root) CheckOutputFolder(config.out_dir);
  torch::set_num_threads(config.schedule.threads);
  std::string device_name = config.schedule.device;
  if (group && device_name == "cuda") device_name += ":" + std::to_string(options.dist.local_rank);
  const torch::Device device(device_name);
  torch::manual_seed(config.schedule.seed);

  // Data and the model's spec (normalisation from the training data, or from the checkpoint).
  // A window that may reach past the border (candidates.mask_off_map) needs only the frame's tile on the map.
  const TrainingData data = LoadTrainingData(config, config.candidates.mask_off_map ? 0 : config.candidates.dense_radius_px);
  std::vector<TrainFrame> val = data.val;
  if (config.validation.frames > 0 && val.size() > static_cast<std::size_t>(config.validation.frames))
    val.resize(static_cast<std::size_t>(config.validation.frames));
  if (group) CheckSameRun(*group, config, data);
  std::optional<LoadedCheckpoint> loaded;
  std::string resume_path;
  if (root && options.resume) {
    resume_path = LatestCheckpoint(config.out_dir);
    if (resume_path.empty()) Fail("train: `resume`: no checkpoint (ckpt_*.ckpt) in ", config.out_dir);
    loaded = LoadCheckpoint(resume_path);
  }
  CheckpointState state;
  state.config = TrainConfigToJson(config);
  state.config_yaml = TrainConfigToYaml(config);
  std::shared_ptr<model::EnergyNet> net;
  std::unique_ptr<torch::optim::Adam> optimizer;
  auto build = [&](const model::ModelSpec& spec) {
    net = model::CreateEnergyNet(spec, device);
    net->set_precision(config.optim.bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32);
    optimizer = std::make_unique<torch::optim::Adam>(
        net->parameters(), torch::optim::AdamOptions(config.optim.lr).weight_decay(config.optim.weight_decay));
  };
  auto restore = [&](const LoadedCheckpoint& from, const std::string& source) {
    RestoreCheckpoint(from, *net, *optimizer, source);
    state.step = from.state.step;
    state.elapsed_s = from.state.elapsed_s;
    state.best_val = from.state.best_val;
    state.has_best = from.state.has_best;
    state.extra = from.state.extra;
  };
  if (root) {
    const model::ModelSpec configured = SpecFromConfig(config);
    std::shared_ptr<model::EnergyNet> init;
    if (!loaded && !options.init_from.empty()) init = LoadInitModel(options.init_from, configured, device);
    model::ModelSpec spec = loaded ? loaded->spec : init ? init->spec() : configured;
    if (init) {  // the configured BEV threshold, on the model file's weights and normalisation
      spec.height_reference = configured.height_reference;
      spec.min_height_m = configured.min_height_m;
    }
    if (!loaded && !init) {
      const Normalization norm = ComputeNormalization(data, config, config.model.norm_frames);
      spec.mean = norm.mean;
      spec.stdev = norm.stdev;
    }
    build(spec);
    if (loaded) restore(*loaded, resume_path);
    if (init) {
      CopyWeights(*init, *net, "train: `init_from` " + options.init_from);
      const nlohmann::json& info = init->spec().info;
      state.extra["init_from"] = {{"file", options.init_from},
                                  {"trained_steps", info.value("trained_steps", std::int64_t{0})},
                                  {"train_seconds", info.value("train_seconds", 0.0)},
                                  {"height_reference", init->spec().height_reference},
                                  {"min_height_m", init->spec().min_height_m}};
    }
  }
  if (group) {
    // Every rank starts from rank 0's state: spec (normalisation), weights, optimiser, step.
    const std::string payload =
        group->ShareFromRoot("start", root ? CheckpointPayload(*net, *optimizer, state) : std::string());
    if (!root) {
      const LoadedCheckpoint start = ParseCheckpointPayload(payload, "rank 0's start state");
      build(start.spec);
      restore(start, "rank 0's start state");
    }
    std::vector<torch::Tensor> tensors = WeightTensors(*net);
    group->Broadcast(tensors);
  }
  net->train(true);
  // The weight average (rank 0 alone: it validates and writes), continued from the checkpoint.
  std::optional<WeightAverage> average;
  if (root && config.optim.ema_decay > 0) {
    average.emplace(*net, config.optim.ema_decay);
    if (loaded && !loaded->average_bytes.empty())
      average->Restore(loaded->average_bytes, loaded->average_updates, resume_path);
  }
  WeightAverage* const average_ptr = average ? &*average : nullptr;
  // What validation scores and the model files hold: the average when there is one.
  model::EnergyNet& shipped = average ? average->net() : *net;

  const ExampleFactory factory(data, config);
  TrainSummary summary;
  summary.rank = group ? group->rank() : 0;
  summary.world_size = group ? group->size() : 1;
  summary.steps_per_epoch = factory.steps_per_epoch();
  summary.total_steps = config.schedule.steps > 0 ? config.schedule.steps : config.schedule.epochs * summary.steps_per_epoch;
  summary.start_step = state.step;
  summary.train_frames = static_cast<int>(data.train.size());
  summary.val_frames = static_cast<int>(val.size());
  std::optional<JsonlLog> log;  // rank 0 alone writes the output folder
  if (root) {
    WriteFileAtomic((fs::path(config.out_dir) / "config.yaml").string(), state.config_yaml);
    log.emplace((fs::path(config.out_dir) / "train_log.jsonl").string());
    log->Write({{"type", "start"},
                {"step", state.step},
                {"resumed_from", resume_path},
                {"init_from", options.init_from},
                {"world_size", summary.world_size},
                {"train_frames", data.train.size()},
                {"val_frames", val.size()},
                {"skipped_near_border", data.skipped_near_border},
                {"steps_per_epoch", summary.steps_per_epoch},
                {"total_steps", summary.total_steps},
                {"parameters", net->parameter_count()},
                {"mean", net->spec().mean},
                {"stdev", net->spec().stdev},
                {"config", state.config}});
  }

  auto save_checkpoint = [&] {
    const std::string path = (fs::path(config.out_dir) / CheckpointName(state.step)).string();
    try {
      SaveCheckpoint(path, *net, *optimizer, state, average_ptr);  // atomic: a failed write leaves the last one whole
    } catch (const Error& e) {
      const std::string last = LatestCheckpoint(config.out_dir);
      Fail("train: could not write the checkpoint of step ", state.step, " (", e.what(), "; disk full?); the last good "
           "checkpoint is ", last.empty() ? std::string("none") : last, ": free space and continue with `resume`");
    }
    auto all = Checkpoints(config.out_dir);
    for (std::size_t i = 0; i + static_cast<std::size_t>(config.schedule.keep_checkpoints) < all.size(); ++i)
      fs::remove(all[i]);
  };
  auto validate = [&](bool with_truth_scores) {
    ValidationReport report = Validate(shipped, data, val, config, with_truth_scores, options.progress);
    nlohmann::json line = ReportJson(report);
    line["type"] = "val";
    line["step"] = state.step;
    line["epoch"] = static_cast<double>(state.step) / static_cast<double>(summary.steps_per_epoch);
    line["elapsed_s"] = state.elapsed_s;
    log->Write(line);
    state.extra["history"].push_back(line);
    if (report.frames > 0 && (!state.has_best || report.mean_error_px < state.best_val)) {
      state.best_val = report.mean_error_px;
      state.has_best = true;
      SaveCheckpoint((fs::path(config.out_dir) / "best.ckpt").string(), *net, *optimizer, state, average_ptr);
      model::SaveModelFile((fs::path(config.out_dir) / "best.ecml").string(), shipped);
    }
    return report;
  };

  const LossOptions loss_options{config.optim.loss, config.optim.score_chunk, config.optim.bf16};
  const bool candidate_softmax = config.optim.loss != "bce" && config.optim.loss != kGeneratorL1;
  std::vector<torch::Tensor> shift_invariant = net->ShiftInvariantParameters(candidate_softmax);
  const auto session_start = std::chrono::steady_clock::now();
  double train_seconds = 0;
  std::int64_t pairs = 0;
  {
    const int shard = summary.rank, shards = summary.world_size;
    // Hard negatives (candidates.mined): mined at the start of every mine_every-step period
    // (and at the start of a run that has none), kept in the checkpoints. The loader makes the
    // batches of one period at a time, so that each uses the period's negatives.
    const int mine_every = config.candidates.mine_every;
    const bool mining = config.candidates.mined > 0;
    MinedNegatives mined;
    if (mining && state.extra.contains("mined")) {
      try {
        mined = MinedNegatives::FromJson(state.extra["mined"], data.train.size(), resume_path);
      } catch (const Error& e) {
        if (root) log::Warn(e.what(), "; mining again");
      }
    }
    auto mine = [&] {
      if (root) {
        mined = MineHardNegatives(*net, data, config, state.step, options.progress);
        state.extra["mined"] = mined.ToJson();
        if (log) log->Write({{"type", "mined"}, {"step", state.step}, {"frames", data.train.size()},
                             {"per_frame", config.candidates.mine_pool}});
      }
      if (group) {
        // Every rank draws from rank 0's negatives, as one process would.
        const std::string shared = group->ShareFromRoot("mined/" + std::to_string(state.step),
                                                        root ? state.extra["mined"].dump() : std::string());
        if (!root) mined = MinedNegatives::FromJson(nlohmann::json::parse(shared), data.train.size(), "rank 0's mining");
      }
    };
    std::unique_ptr<BatchLoader> loader;
    std::int64_t loader_end = 0;
    ProgressBar bar("train", static_cast<std::size_t>(summary.total_steps - state.step), "steps", options.progress && root);
    while (state.step < summary.total_steps) {
      if (!loader || state.step >= loader_end) {
        loader.reset();  // its thread has stopped: the negatives may change
        if (mining && mined.step != state.step && (mined.empty() || state.step % mine_every == 0)) mine();
        loader_end = mining ? std::min(summary.total_steps, (state.step / mine_every + 1) * mine_every)
                            : summary.total_steps;
        loader = std::make_unique<BatchLoader>(
            [&](std::int64_t s) { return factory.MakeBatch(s, shard, shards, mining ? &mined : nullptr); }, state.step,
            loader_end);
      }
      const Batch batch = loader->Next();
      ECML_CHECK(batch.step == state.step, "batch ", batch.step, " for step ", state.step);
      const auto step_start = std::chrono::steady_clock::now();
      optimizer->zero_grad();
      double loss = 0;
      double step_pairs = 0;
      // Each example's share of the step's mean, whichever rank makes it.
      const double scale = 1.0 / static_cast<double>(batch.global_examples);
      std::string frames;
      for (const Example& ex : batch.examples) frames += (frames.empty() ? "" : ", ") + ex.scan_path;
      auto stop = [&](const std::string& why) {
        // Stop before the optimiser step: the weights and the last checkpoint stay good.
        const std::string last = root ? LatestCheckpoint(config.out_dir) : std::string("on rank 0");
        Fail("train: step ", state.step + 1, " (frames ", frames, "): ", why, "; stopped, the last good checkpoint is ",
             last.empty() ? std::string("none (no step was saved)") : last);
      };
      try {
        for (const Example& ex : batch.examples) {
          // The model's own randomness (dropout, stochastic depth) per example too, so that a
          // group draws what one process draws.
          torch::manual_seed(MixSeed(MixSeed(config.schedule.seed, 4, static_cast<std::uint64_t>(state.step)), 5,
                                     static_cast<std::uint64_t>(ex.index)));
          const ExampleLoss l = AccumulateExampleGradient(*net, ex, loss_options, scale);
          loss += l.loss * scale;
          step_pairs += l.pairs;
        }
        if (options.loss_hook) options.loss_hook(state.step, loss);
        if (!group && !std::isfinite(loss)) Fail("the loss is not finite (", loss, "); lower `optim.lr`?");
      } catch (const Error& e) {
        stop(e.what());
      }
      for (torch::Tensor& p : shift_invariant)
        if (p.grad().defined()) p.mutable_grad().zero_();
      bool out_of_time = config.schedule.time_limit_min > 0 &&
                         Seconds(session_start) > 60.0 * config.schedule.time_limit_min;
      if (group) {
        // The group's gradient, loss and pairs, and one decision to stop, shared by every rank.
        AllReduceGradients(*group, *net);
        torch::Tensor totals = torch::tensor({loss, step_pairs, out_of_time ? 1.0 : 0.0,
                                              std::isfinite(loss) ? 0.0 : 1.0}, torch::kFloat64);
        group->AllReduceSum({totals});
        loss = totals[0].item<double>();
        step_pairs = totals[1].item<double>();
        out_of_time = totals[2].item<double>() > 0;
        if (totals[3].item<double>() > 0 || !std::isfinite(loss))
          stop("the loss of the group is not finite (" + std::to_string(loss) + "); lower `optim.lr`?");
      }
      const double lr = LearningRate(config.optim, state.step, summary.total_steps);
      SetLearningRate(*optimizer, lr);
      optimizer->step();
      if (average) average->Update(*net);
      const double dt = Seconds(step_start);
      train_seconds += dt;
      pairs += static_cast<std::int64_t>(step_pairs);
      state.elapsed_s += dt;
      ++state.step;
      const double rate = static_cast<double>(pairs) / std::max(1e-9, train_seconds);
      if (log && state.step % config.schedule.log_every == 0)
        log->Write({{"type", "step"},
                    {"step", state.step},
                    {"epoch", static_cast<double>(state.step) / static_cast<double>(summary.steps_per_epoch)},
                    {"loss", loss},
                    {"pairs", static_cast<std::int64_t>(step_pairs)},
                    {"step_s", dt},
                    {"pairs_per_s", rate},
                    {"lr", lr},
                    {"elapsed_s", state.elapsed_s}});
      std::ostringstream status;
      status << std::fixed << std::setprecision(4) << "loss " << loss << std::setprecision(1) << " | " << rate
             << " pairs/s | epoch " << (state.step - 1) / summary.steps_per_epoch + 1;
      bar.Advance(1, status.str());
      const bool epoch_end = state.step % summary.steps_per_epoch == 0;
      const bool val_due = config.schedule.val_every > 0 ? state.step % config.schedule.val_every == 0 : epoch_end;
      if (val_due && !val.empty() && state.step < summary.total_steps) {
        if (root) validate(false);
        if (group) group->WaitForRoot("validated/" + std::to_string(state.step));
      }
      if (root && (epoch_end || out_of_time || state.step % config.schedule.checkpoint_every == 0 ||
                   state.step == summary.total_steps))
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
  if (options.on_finish) options.on_finish(*net);
  if (!root) return summary;  // rank 0 validates and writes the model

  // Final validation, the posterior temperature (maximum likelihood on held-out frames), model file.
  if (options.final_validation && !val.empty()) {
    summary.final_validation = validate(true);
    summary.temperature = FitTemperatureMl(summary.final_validation.outcomes);
    log->Write({{"type", "temperature"}, {"step", state.step}, {"temperature", summary.temperature}});
  }
  model::ModelSpec trained = net->spec();
  trained.temperature = summary.temperature;
  trained.info = {{"trained_steps", state.step},
                              {"train_frames", data.train.size()},
                              {"train_seconds", state.elapsed_s},
                              {"command", options.command_line},
                              {"config", state.config},
                              {"validation", ReportJson(summary.final_validation)}};
  if (state.extra.contains("init_from")) trained.info["init_from"] = state.extra["init_from"];
  summary.model_path = (fs::path(config.out_dir) / "model.ecml").string();
  if (average) {
    // model.ecml holds the average (validated, temperature fitted on it); model-raw.ecml the last
    // weights with the same spec, to compare the two on held-out places.
    model::ModelSpec raw = trained;
    raw.info["weights"] = "last";
    net->set_spec(raw, "the trained model's last weights");
    model::SaveModelFile((fs::path(config.out_dir) / "model-raw.ecml").string(), *net);
    trained.info["weights"] = "average";
    trained.info["weight_average"] = {{"decay", average->decay()}, {"updates", average->updates()}};
    average->net().set_spec(trained, "the trained model");
  } else {
    net->set_spec(trained, "the trained model");
  }
  model::SaveModelFile(summary.model_path, shipped);
  save_checkpoint();
  log->Write({{"type", "end"},
             {"step", state.step},
             {"session_train_s", summary.seconds},
             {"pairs_per_s", summary.pairs_per_second},
             {"seconds_per_epoch", summary.seconds_per_epoch},
             {"stopped_by_time_limit", summary.stopped_by_time_limit},
             {"model", summary.model_path}});
  return summary;
}

}  // namespace ecml::train
