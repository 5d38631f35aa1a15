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
#include "ecml/model/compute.h"
#include "ecml/model/model_file.h"
#include "ecml/train/batch_loader.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/example.h"
#include "ecml/train/expected_tile_loss.h"
#include "ecml/train/hard_negatives.h"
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

/// Appends JSON lines to OUT/train_log.jsonl. A line cut short by a full disk before a resume is
/// ended first, so that every later line is whole.
class JsonlLog {
 public:
  explicit JsonlLog(const std::string& path) : path_(path) {
    const bool cut = [&] {
      std::ifstream in(path, std::ios::binary | std::ios::ate);
      if (!in || in.tellg() <= 0) return false;
      in.seekg(-1, std::ios::end);
      return in.get() != '\n';
    }();
    out_.open(path, std::ios::app);
    if (!out_) Fail("train log ", path, ": cannot open for writing");
    if (cut) out_ << "\n";
  }
  /// Throws ecml::Error when the line cannot be written whole (a full disk).
  void Write(const nlohmann::json& line) {
    out_ << line.dump() << "\n";
    out_.flush();
    if (!out_) Fail("train log ", path_, ": cannot write (disk full?)");
  }

 private:
  std::string path_;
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
  // So may the BEV's side of a siamese (its towers are convolutions: the same weights make a
  // template of any size).
  model::ModelSpec same_threshold = want;
  same_threshold.height_reference = net->spec().height_reference;
  same_threshold.min_height_m = net->spec().min_height_m;
  if (want.kind() == model::ModelKind::kSiamese) same_threshold.bev_px = net->spec().bev_px;
  const std::string difference = model::NetworkDifference(net->spec(), same_threshold);
  if (!difference.empty())
    Fail("train: `init_from` ", path, ": the model file and the config differ in ", difference,
         " (train with the model's settings, or without `init_from`)");
  return net;
}

/// The learning rate of optimiser step `step` (0-based) of `total`.
double LearningRate(const TrainConfig::Optim& optim, std::int64_t step, std::int64_t total) {
  if (optim.lr_schedule != LrSchedule::kCosine || total <= 1) return optim.lr;
  const double t = std::clamp(static_cast<double>(step) / static_cast<double>(total - 1), 0.0, 1.0);
  return optim.lr_min + (optim.lr - optim.lr_min) * 0.5 * (1.0 + std::cos(M_PI * t));
}

void SetLearningRate(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

}  // namespace

namespace {

/// One call of Train, as its stages in order: check the options and join the group, load the
/// data, build the model (fresh, from a checkpoint or from a model file; every rank from rank
/// 0's), start the log, run the optimiser steps, then validate, fit the temperature and write the
/// model files. The stages share the run's state here.
class TrainRun {
 public:
  TrainRun(const TrainConfig& config, const TrainRunOptions& options) : config_(config), options_(options) {}

  TrainSummary Run() {
    CheckOptionsAndJoinGroup();
    LoadData();
    BuildModel();
    StartLog();
    RunSteps();
    return Finish();
  }

 private:
  void CheckOptionsAndJoinGroup() {
    ValidateTrainConfig(config_);
    // The architecture's options too (typed and ranged), before minutes of data loading.
    model::CheckArchOptions(SpecFromConfig(config_));
    if (config_.out_dir.empty()) Fail("train: no output folder (`out_dir`)");
    if (config_.validation.search == ValidationSearch::kCascade)
      Fail("train: `validation.search` cascade needs a proposal model: it is for evaluating a model "
           "(`proposal_model`); train with exhaustive or two-stage");
    // The group first, so that a misconfigured one fails before minutes of data loading.
    if (options_.dist.distributed()) group_ = std::make_unique<ProcessGroup>(options_.dist);
    root_ = !group_ || group_->root();
    if (group_ && config_.optim.batch_frames < group_->size())
      Fail("train: `optim.batch_frames` is ", config_.optim.batch_frames, " but the group has ", group_->size(),
           " ranks: each rank needs at least one frame per step");
    if (root_) CheckOutputFolder(config_.out_dir);
    model::SetComputeThreads(config_.schedule.threads);
    std::string device_name = config_.schedule.device;
    if (group_ && device_name == "cuda") device_name += ":" + std::to_string(options_.dist.local_rank);
    device_ = torch::Device(device_name);
    torch::manual_seed(config_.schedule.seed);
    config_.optim.bf16 = model::Bf16WhereNative(config_.optim.bf16, device_, "`optim.bf16`");
  }

  /// The frames, the validation frames, and the checkpoint to resume from (rank 0).
  void LoadData() {
    // A window that may reach past the border (candidates.mask_off_map) needs only the frame's tile on the map.
    data_ = LoadTrainingData(config_, config_.candidates.mask_off_map ? 0 : config_.candidates.dense_radius_px);
    val_ = data_.val;
    if (config_.validation.frames > 0 && val_.size() > static_cast<std::size_t>(config_.validation.frames))
      val_.resize(static_cast<std::size_t>(config_.validation.frames));
    if (group_) CheckSameRun(*group_, config_, data_);
    if (root_ && options_.resume) {
      resume_path_ = LatestCheckpoint(config_.out_dir);
      if (resume_path_.empty()) Fail("train: `resume`: no checkpoint (ckpt_*.ckpt) in ", config_.out_dir);
      loaded_ = LoadCheckpoint(resume_path_);
    }
    state_.config = TrainConfigToJson(config_);
    state_.config_yaml = TrainConfigToYaml(config_);
  }

  void Build(const model::ModelSpec& spec) {
    net_ = model::CreateEnergyNet(spec, device_);
    net_->set_precision(config_.optim.bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32);
    optimizer_ = std::make_unique<torch::optim::Adam>(
        net_->parameters(), torch::optim::AdamOptions(config_.optim.lr).weight_decay(config_.optim.weight_decay));
  }

  void Restore(const LoadedCheckpoint& from, const std::string& source) {
    RestoreCheckpoint(from, *net_, *optimizer_, source);
    state_.step = from.state.step;
    state_.elapsed_s = from.state.elapsed_s;
    state_.best_val = from.state.best_val;
    state_.has_best = from.state.has_best;
    state_.extra = from.state.extra;
  }

  /// The network and optimiser: from the checkpoint, from a model file's weights (the config's BEV
  /// threshold), or fresh with the training data's normalisation; every rank from rank 0's state.
  /// Then the weight average (rank 0 alone: it validates and writes), continued from the checkpoint.
  void BuildModel() {
    if (root_) {
      const model::ModelSpec configured = SpecFromConfig(config_);
      std::shared_ptr<model::EnergyNet> init;
      if (!loaded_ && !options_.init_from.empty()) init = LoadInitModel(options_.init_from, configured, device_);
      model::ModelSpec spec = loaded_ ? loaded_->spec : init ? init->spec() : configured;
      if (init) {  // the configured BEV threshold and side, on the model file's weights and normalisation
        spec.height_reference = configured.height_reference;
        spec.min_height_m = configured.min_height_m;
        spec.mount_height_m = configured.mount_height_m;
        spec.bev_px = configured.bev_px;
      }
      if (!loaded_ && !init) {
        const Normalization norm = ComputeNormalization(data_, config_, config_.model.norm_frames);
        spec.mean = norm.mean;
        spec.stdev = norm.stdev;
      }
      Build(spec);
      if (loaded_) Restore(*loaded_, resume_path_);
      if (init) {
        CopyWeights(*init, *net_, "train: `init_from` " + options_.init_from);
        const nlohmann::json& info = init->spec().info;
        state_.extra["init_from"] = {{"file", options_.init_from},
                                     {"trained_steps", info.value("trained_steps", std::int64_t{0})},
                                     {"train_seconds", info.value("train_seconds", 0.0)},
                                     {"height_reference", init->spec().height_reference},
                                     {"min_height_m", init->spec().min_height_m},
                                     {"bev_px", init->spec().lidar_px()}};
      }
    }
    if (group_) {
      // Every rank starts from rank 0's state: spec (normalisation), weights, optimiser, step.
      const std::string payload =
          group_->ShareFromRoot("start", root_ ? CheckpointPayload(*net_, *optimizer_, state_) : std::string());
      if (!root_) {
        const LoadedCheckpoint start = ParseCheckpointPayload(payload, "rank 0's start state");
        Build(start.spec);
        Restore(start, "rank 0's start state");
      }
      std::vector<torch::Tensor> tensors = WeightTensors(*net_);
      group_->Broadcast(tensors);
    }
    net_->train(true);
    if (root_ && config_.optim.ema_decay > 0) {
      average_.emplace(*net_, config_.optim.ema_decay);
      if (loaded_ && !loaded_->average_bytes.empty())
        average_->Restore(loaded_->average_bytes, loaded_->average_updates, resume_path_);
    }
  }

  WeightAverage* Average() { return average_ ? &*average_ : nullptr; }
  /// What validation scores and the model files hold: the average when there is one.
  model::EnergyNet& Shipped() { return average_ ? average_->net() : *net_; }

  /// The example factory, the run's size, and (rank 0) the output folder's config and log.
  void StartLog() {
    factory_ = std::make_unique<ExampleFactory>(data_, config_);
    summary_.rank = group_ ? group_->rank() : 0;
    summary_.world_size = group_ ? group_->size() : 1;
    summary_.steps_per_epoch = factory_->steps_per_epoch();
    summary_.total_steps =
        config_.schedule.steps > 0 ? config_.schedule.steps : config_.schedule.epochs * summary_.steps_per_epoch;
    summary_.start_step = state_.step;
    summary_.train_frames = static_cast<int>(data_.train.size());
    summary_.val_frames = static_cast<int>(val_.size());
    if (!root_) return;  // rank 0 alone writes the output folder
    WriteFileAtomic((fs::path(config_.out_dir) / "config.yaml").string(), state_.config_yaml);
    log_.emplace((fs::path(config_.out_dir) / "train_log.jsonl").string());
    WriteLog({{"type", "start"},
                 {"step", state_.step},
                 {"resumed_from", resume_path_},
                 {"init_from", options_.init_from},
                 {"world_size", summary_.world_size},
                 {"train_frames", data_.train.size()},
                 {"val_frames", val_.size()},
                 {"skipped_near_border", data_.skipped_near_border},
                 {"steps_per_epoch", summary_.steps_per_epoch},
                 {"total_steps", summary_.total_steps},
                 {"parameters", net_->parameter_count()},
                 {"mean", net_->spec().mean},
                 {"stdev", net_->spec().stdev},
                 {"config", state_.config}});
  }

  /// The last good checkpoint, for messages: its path, or "none".
  std::string LastGood() const {
    const std::string last = LatestCheckpoint(config_.out_dir);
    return last.empty() ? std::string("none") : last;
  }

  /// One line of the log (rank 0); a full disk stops the run naming the last good checkpoint.
  void WriteLog(const nlohmann::json& line) {
    try {
      log_->Write(line);
    } catch (const Error& e) {
      Fail("train: ", e.what(), "; the last good checkpoint is ", LastGood(), ": free space and continue with `resume`");
    }
  }

  void SaveStepCheckpoint() {
    const std::string path = (fs::path(config_.out_dir) / CheckpointName(state_.step)).string();
    try {
      SaveCheckpoint(path, *net_, *optimizer_, state_, Average());  // atomic: a failed write leaves the last one whole
    } catch (const Error& e) {
      Fail("train: could not write the checkpoint of step ", state_.step, " (", e.what(), "); the last good "
           "checkpoint is ", LastGood(), ": free space and continue with `resume`");
    }
    auto all = Checkpoints(config_.out_dir);
    for (std::size_t i = 0; i + static_cast<std::size_t>(config_.schedule.keep_checkpoints) < all.size(); ++i)
      fs::remove(all[i]);
  }

  /// Rank 0: validates the shipped weights, logs the report, keeps the best model.
  ValidationReport ValidateNow(bool with_truth_scores) {
    ValidationReport report = Validate(Shipped(), data_, val_, config_, with_truth_scores, options_.progress);
    nlohmann::json line = ReportJson(report);
    line["type"] = "val";
    line["step"] = state_.step;
    line["epoch"] = static_cast<double>(state_.step) / static_cast<double>(summary_.steps_per_epoch);
    line["elapsed_s"] = state_.elapsed_s;
    WriteLog(line);
    state_.extra["history"].push_back(line);
    if (report.frames > 0 && (!state_.has_best || report.mean_error_px < state_.best_val)) {
      state_.best_val = report.mean_error_px;
      state_.has_best = true;
      SaveCheckpoint((fs::path(config_.out_dir) / "best.ckpt").string(), *net_, *optimizer_, state_, Average());
      model::SaveModelFile((fs::path(config_.out_dir) / "best.ecml").string(), Shipped());
    }
    return report;
  }

  /// Hard negatives (candidates.mined): rank 0 mines, every rank draws from its pools.
  void Mine(MinedNegatives& mined) {
    if (root_) {
      mined = MineHardNegatives(*net_, data_, config_, state_.step, options_.progress);
      state_.extra["mined"] = mined.ToJson();
      if (log_) WriteLog({{"type", "mined"}, {"step", state_.step}, {"frames", data_.train.size()},
                             {"per_frame", config_.candidates.mine_pool}});
    }
    if (group_) {
      // Every rank draws from rank 0's negatives, as one process would.
      const std::string shared = group_->ShareFromRoot("mined/" + std::to_string(state_.step),
                                                       root_ ? state_.extra["mined"].dump() : std::string());
      if (!root_) mined = MinedNegatives::FromJson(nlohmann::json::parse(shared), data_.train.size(), "rank 0's mining");
    }
  }

  /// Stops the run before the optimiser step of `frames`: the weights and the last checkpoint stay good.
  [[noreturn]] void Stop(const std::string& frames, const std::string& why) {
    const std::string last = root_ ? LatestCheckpoint(config_.out_dir) : std::string("on rank 0");
    Fail("train: step ", state_.step + 1, " (frames ", frames, "): ", why, "; stopped, the last good checkpoint is ",
         last.empty() ? std::string("none (no step was saved)") : last);
  }

  /// The gradients of one step's examples (zeroed first), accumulated as each one's share of the
  /// group's mean; returns this rank's loss and adds its pairs. Stops on an error or a non-finite loss.
  double Gradients(const Batch& batch, const LossOptions& loss_options, const std::string& frames, double* pairs) {
    optimizer_->zero_grad();
    double loss = 0;
    // Each example's share of the step's mean, whichever rank makes it.
    const double scale = 1.0 / static_cast<double>(batch.global_examples);
    try {
      for (const Example& ex : batch.examples) {
        // The model's own randomness (dropout, stochastic depth) per example too, so that a
        // group draws what one process draws.
        torch::manual_seed(MixSeed(MixSeed(config_.schedule.seed, 4, static_cast<std::uint64_t>(state_.step)), 5,
                                   static_cast<std::uint64_t>(ex.index)));
        const ExampleLoss l = AccumulateExampleGradient(*net_, ex, loss_options, scale);
        loss += l.loss * scale;
        *pairs += l.pairs;
      }
      if (options_.loss_hook) options_.loss_hook(state_.step, loss);
      if (!group_ && !std::isfinite(loss)) Fail("the loss is not finite (", loss, "); lower `optim.lr`?");
    } catch (const Error& e) {
      Stop(frames, e.what());
    }
    return loss;
  }

  /// The step just taken: a log line every log_every steps; returns the progress bar's status.
  /// `step_s` is the step's compute, `wait_s` the time it waited for the loader before it.
  std::string LogStep(double loss, double step_pairs, double seconds, double wait_s, double lr) {
    const double rate = static_cast<double>(pairs_) / std::max(1e-9, train_seconds_);
    if (log_ && state_.step % config_.schedule.log_every == 0)
      WriteLog({{"type", "step"},
                   {"step", state_.step},
                   {"epoch", static_cast<double>(state_.step) / static_cast<double>(summary_.steps_per_epoch)},
                   {"loss", loss},
                   {"pairs", static_cast<std::int64_t>(step_pairs)},
                   {"step_s", seconds},
                   {"wait_s", wait_s},
                   {"pairs_per_s", rate},
                   {"lr", lr},
                   {"elapsed_s", state_.elapsed_s}});
    std::ostringstream status;
    status << std::fixed << std::setprecision(4) << "loss " << loss << std::setprecision(1) << " | " << rate
           << " pairs/s | epoch " << (state_.step - 1) / summary_.steps_per_epoch + 1;
    return status.str();
  }

  /// The optimiser steps, until the run's last step or the time limit.
  void RunSteps() {
    const LossOptions loss_options{config_.optim.loss, config_.optim.score_chunk, config_.optim.bf16,
                                   config_.optim.graph_pairs, config_.optim.geometry_weight};
    const bool candidate_softmax = IsCandidateSoftmax(config_.optim.loss);
    std::vector<torch::Tensor> shift_invariant = net_->ShiftInvariantParameters(candidate_softmax);
    const auto session_start = std::chrono::steady_clock::now();
    const int shard = summary_.rank, shards = summary_.world_size;
    // Hard negatives (candidates.mined): mined at the start of every mine_every-step period
    // (and at the start of a run that has none), kept in the checkpoints. The loader makes the
    // batches of one period at a time, so that each uses the period's negatives.
    const int mine_every = config_.candidates.mine_every;
    const bool mining = config_.candidates.mined > 0;
    MinedNegatives mined;
    if (mining && state_.extra.contains("mined")) {
      try {
        mined = MinedNegatives::FromJson(state_.extra["mined"], data_.train.size(), resume_path_);
      } catch (const Error& e) {
        if (root_) log::Warn(e.what(), "; mining again");
      }
    }
    std::unique_ptr<BatchLoader> loader;
    std::int64_t loader_end = 0;
    ProgressBar bar("train", static_cast<std::size_t>(summary_.total_steps - state_.step), "steps",
                    options_.progress && root_);
    while (state_.step < summary_.total_steps) {
      if (!loader || state_.step >= loader_end) {
        loader.reset();  // its thread has stopped: the negatives may change
        if (mining && mined.step != state_.step && (mined.empty() || state_.step % mine_every == 0)) Mine(mined);
        loader_end = mining ? std::min(summary_.total_steps, (state_.step / mine_every + 1) * mine_every)
                            : summary_.total_steps;
        loader = std::make_unique<BatchLoader>(
            [&](std::int64_t s) { return factory_->MakeBatch(s, shard, shards, mining ? &mined : nullptr); },
            state_.step, loader_end);
      }
      const auto wait_start = std::chrono::steady_clock::now();
      const Batch batch = loader->Next();
      ECML_CHECK(batch.step == state_.step, "batch ", batch.step, " for step ", state_.step);
      const double wait_s = Seconds(wait_start);  // the step waited this long for its data
      const auto step_start = std::chrono::steady_clock::now();
      std::string frames;
      for (const Example& ex : batch.examples) frames += (frames.empty() ? "" : ", ") + ex.scan_path;
      double step_pairs = 0;
      double loss = Gradients(batch, loss_options, frames, &step_pairs);
      for (torch::Tensor& p : shift_invariant)
        if (p.grad().defined()) p.mutable_grad().zero_();
      bool out_of_time = config_.schedule.time_limit_min > 0 &&
                         Seconds(session_start) > 60.0 * config_.schedule.time_limit_min;
      if (group_) {
        // The group's gradient, loss and pairs, and one decision to stop, shared by every rank.
        AllReduceGradients(*group_, *net_);
        torch::Tensor totals = torch::tensor({loss, step_pairs, out_of_time ? 1.0 : 0.0,
                                              std::isfinite(loss) ? 0.0 : 1.0}, torch::kFloat64);
        group_->AllReduceSum({totals});
        loss = totals[0].item<double>();
        step_pairs = totals[1].item<double>();
        out_of_time = totals[2].item<double>() > 0;
        if (totals[3].item<double>() > 0 || !std::isfinite(loss))
          Stop(frames, "the loss of the group is not finite (" + std::to_string(loss) + "); lower `optim.lr`?");
      }
      const double lr = LearningRate(config_.optim, state_.step, summary_.total_steps);
      SetLearningRate(*optimizer_, lr);
      optimizer_->step();
      if (average_) average_->Update(*net_);
      const double dt = Seconds(step_start);
      train_seconds_ += dt;
      pairs_ += static_cast<std::int64_t>(step_pairs);
      state_.elapsed_s += dt;
      ++state_.step;
      bar.Advance(1, LogStep(loss, step_pairs, dt, wait_s, lr));
      const bool epoch_end = state_.step % summary_.steps_per_epoch == 0;
      const bool val_due = config_.schedule.val_every > 0 ? state_.step % config_.schedule.val_every == 0 : epoch_end;
      if (val_due && !val_.empty() && state_.step < summary_.total_steps) {
        if (root_) ValidateNow(false);
        if (group_) group_->WaitForRoot("validated/" + std::to_string(state_.step));
      }
      if (root_ && (epoch_end || out_of_time || state_.step % config_.schedule.checkpoint_every == 0 ||
                    state_.step == summary_.total_steps))
        SaveStepCheckpoint();
      if (out_of_time) {
        summary_.stopped_by_time_limit = true;
        break;
      }
    }
    bar.Finish();
  }

  /// The run's figures; on rank 0 the final validation, the posterior temperature (maximum
  /// likelihood on held-out frames), the model files and the last checkpoint.
  TrainSummary Finish() {
    summary_.steps_done = state_.step - summary_.start_step;
    summary_.seconds = train_seconds_;
    summary_.pairs_per_second = static_cast<double>(pairs_) / std::max(1e-9, train_seconds_);
    summary_.seconds_per_epoch = summary_.steps_done > 0 ? train_seconds_ / static_cast<double>(summary_.steps_done) *
                                                               static_cast<double>(summary_.steps_per_epoch)
                                                         : 0.0;
    if (options_.on_finish) options_.on_finish(*net_);
    if (!root_) return summary_;  // rank 0 validates and writes the model
    if (options_.final_validation && !val_.empty()) {
      summary_.final_validation = ValidateNow(true);
      summary_.temperature = FitTemperatureMl(summary_.final_validation.outcomes);
      WriteLog({{"type", "temperature"}, {"step", state_.step}, {"temperature", summary_.temperature}});
    }
    model::ModelSpec trained = net_->spec();
    trained.temperature = summary_.temperature;
    trained.info = {{"trained_steps", state_.step},
                    {"train_frames", data_.train.size()},
                    {"train_seconds", state_.elapsed_s},
                    {"command", options_.command_line},
                    {"config", state_.config},
                    {"validation", ReportJson(summary_.final_validation)}};
    if (state_.extra.contains("init_from")) trained.info["init_from"] = state_.extra["init_from"];
    summary_.model_path = (fs::path(config_.out_dir) / "model.ecml").string();
    if (average_) {
      // model.ecml holds the average (validated, temperature fitted on it); model-raw.ecml the last
      // weights with the same spec, to compare the two on held-out places.
      model::ModelSpec raw = trained;
      raw.info["weights"] = "last";
      net_->set_spec(raw, "the trained model's last weights");
      model::SaveModelFile((fs::path(config_.out_dir) / "model-raw.ecml").string(), *net_);
      trained.info["weights"] = "average";
      trained.info["weight_average"] = {{"decay", average_->decay()}, {"updates", average_->updates()}};
      average_->net().set_spec(trained, "the trained model");
    } else {
      net_->set_spec(trained, "the trained model");
    }
    model::SaveModelFile(summary_.model_path, Shipped());
    SaveStepCheckpoint();
    WriteLog({{"type", "end"},
                 {"step", state_.step},
                 {"session_train_s", summary_.seconds},
                 {"pairs_per_s", summary_.pairs_per_second},
                 {"seconds_per_epoch", summary_.seconds_per_epoch},
                 {"stopped_by_time_limit", summary_.stopped_by_time_limit},
                 {"model", summary_.model_path}});
    return summary_;
  }

  TrainConfig config_;  // a copy: optim.bf16 is resolved for this machine (model::Bf16WhereNative)
  const TrainRunOptions& options_;
  std::unique_ptr<ProcessGroup> group_;
  bool root_ = true;
  torch::Device device_{torch::kCPU};
  TrainingData data_;
  std::vector<TrainFrame> val_;
  std::optional<LoadedCheckpoint> loaded_;
  std::string resume_path_;
  CheckpointState state_;
  std::shared_ptr<model::EnergyNet> net_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::optional<WeightAverage> average_;
  std::unique_ptr<ExampleFactory> factory_;
  TrainSummary summary_;
  std::optional<JsonlLog> log_;
  double train_seconds_ = 0;
  std::int64_t pairs_ = 0;
};

}  // namespace

TrainSummary Train(const TrainConfig& config, const TrainRunOptions& options) {
  return TrainRun(config, options).Run();
}

}  // namespace ecml::train
