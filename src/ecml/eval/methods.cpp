#include "ecml/eval/methods.h"

#include <algorithm>
#include <optional>
#include <random>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/model/canny_energy.h"
#include "ecml/model/compute.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_file.h"
#include "ecml/model/model_spec.h"
#include "ecml/localize/ensemble.h"
#include "ecml/localize/localize.h"
#include "ecml/search/posterior.h"

namespace ecml::eval {

search::SearchOptions BaseSearch(const MethodOptions& o, const Query& q, search::SearchMethod method) {
  search::SearchOptions s;
  s.method = method;
  s.headings = q.headings;
  s.stride_px = o.stride_px;
  s.stride_deg = o.stride_deg;
  s.top_k = o.top_k;
  s.batch_size = o.batch;
  return s;
}

namespace {

/// The Canny baseline's scores are cosines in [0, 1]; nothing is fitted, this temperature only
/// turns them into a posterior for the confidence column (documented in the report).
constexpr double kCannyTemperature = 0.02;

std::shared_ptr<model::EnergyNet> LoadChecked(const std::string& what, const std::string& path,
                                              const MethodOptions& o) {
  auto net = model::LoadModelFile(path, torch::kCPU);
  if (net->tile_px() != o.tile_px || std::abs(net->spec().mpp - o.mpp) > 1e-6)
    Fail(what, " model ", path, ": its tiles (", net->tile_px(), " px at ", net->spec().mpp,
         " m/px) are not the protocol's (", o.tile_px, " px at ", o.mpp, " m/px)");
  net->train(false);
  const bool bf16 = model::Bf16WhereNative(o.bf16, torch::kCPU, what + " model, method.bf16");
  net->set_precision(bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32);
  net->set_template_turn_deg(o.template_turn_deg);
  if (o.mount_height_m >= 0) model::SetMountHeight(*net, o.mount_height_m, path);
  net->set_map_standardize(o.map_standardize);
  return net;
}

class ModelMethod final : public Method {
 public:
  ModelMethod(std::string name, std::string path, const MethodOptions& options)
      : name_(std::move(name)), path_(std::move(path)), options_(options),
        net_(LoadChecked(name_, path_, options)), renderer_(model::BevOptionsFor(net_->spec())) {
    if (options_.search == search::SearchKind::kCascade) {
      if (options_.proposal_model.empty()) Fail(name_, ": `search` cascade needs `proposal_model` (a dense model)");
      std::vector<std::string> files{options_.proposal_model};
      files.insert(files.end(), options_.proposal_ensemble_with.begin(), options_.proposal_ensemble_with.end());
      proposals_ = localize::LoadDensePool(
          files, options_.proposal_test_time_turns,
          [this](const std::string& file) { return LoadChecked(name_ + " proposal", file, options_); },
          "`proposal_model`", "`proposal_ensemble_with`");
    } else if (!options_.proposal_ensemble_with.empty()) {
      Fail(name_, ": `proposal_ensemble_with` ", options_.proposal_ensemble_with.front(),
           " is for `search` cascade");
    }
    for (const std::string& file : options_.ensemble_with) {
      if (Cascade()) Fail(name_, ": the cascade's scorer cannot be pooled with other models (", file, ")");
      partners_.push_back(LoadChecked(name_ + " ensemble member", file, options_));
    }
  }
  const std::string& name() const override { return name_; }
  std::string description() const override {
    const int views = options_.test_time_turns * (options_.test_time_mirror ? 2 : 1);
    std::string pooled;
    for (const std::string& file : options_.ensemble_with) pooled += " + " + file;
    std::string proposed;
    if (Cascade()) {
      proposed = ", proposals from " + options_.proposal_model;
      for (const std::string& file : options_.proposal_ensemble_with) proposed += " + " + file;
      if (options_.proposal_test_time_turns > 1)
        proposed += " at " + std::to_string(options_.proposal_test_time_turns) + " views each";
    }
    return path_ + pooled + " (" + net_->spec().arch + ", " + SearchName() + " search" + proposed +
           (views > 1 && !Cascade() ? ", " + std::to_string(views) + " test-time views" : "") +
           (partners_.empty() ? "" : " per model") + ")";
  }

  Answer Localize(const Query& q) override {
    torch::NoGradGuard no_grad;
    const torch::Tensor rgb = model::ImageToTensor(q.map_rgb);
    const bool views = (options_.test_time_turns > 1 || options_.test_time_mirror || !partners_.empty()) && !Cascade();
    std::optional<localize::ModelPoseEnergy> energy;  // one view: the model's own energy
    if (!views) energy.emplace(*net_, renderer_, q.cloud, rgb, options_.batch);
    const auto energy_fn = [&energy](const std::vector<search::GridPose>& p) { return (*energy)(p); };
    Answer a;
    a.search = SearchName();
    const double mpp = net_->spec().mpp;
    // A dense model is the cascade's first stage already: it refines nothing, it scores everything.
    if (Cascade()) {
      localize::EnsemblePoseEnergy proposal(proposals_.views, q.cloud, rgb, options_.batch);
      const search::CascadeOptions c = search::WithPooledProposals(options_.cascade, net_->spec().temperature);
      search::CascadeResult cr = localize::CascadeEnsemble(
          proposal, energy_fn, q.grid, BaseSearch(options_, q, search::SearchMethod::kExhaustive), c);
      a.confidence = search::CascadeConfidence(cr, mpp, c.proposal_temperature);
      a.temperature = search::RefinedPosteriorTemperature(c);
      a.result = std::move(cr.result);
      return a;
    }
    if (views) {  // the views (and models) pooled as an ensemble's members: the posterior at temperature 1
      localize::Ensemble members;
      members.Add(*net_, path_);
      for (std::size_t k = 0; k < partners_.size(); ++k) members.Add(*partners_[k], options_.ensemble_with[k]);
      localize::EnsemblePoseEnergy pooled(members.Views(options_.test_time_turns, options_.test_time_mirror), q.cloud,
                                        rgb, options_.batch);
      a.result = localize::SearchEnsemble(pooled, q.grid, BaseSearch(options_, q, Chosen()));
      a.temperature = 1.0;
    } else {
      a.result = search::SearchEnergies(energy_fn, q.grid, BaseSearch(options_, q, Chosen()));
      a.temperature = net_->spec().temperature;
    }
    a.confidence = search::MoveBestToPosteriorMode(a.result, mpp, a.temperature).confidence;  // as ecml localize
    return a;
  }

 private:
  bool Cascade() const { return options_.search == search::SearchKind::kCascade && !net_->dense(); }
  search::SearchMethod Chosen() const {
    if (!options_.search || options_.search == search::SearchKind::kCascade)
      return net_->dense() ? search::SearchMethod::kExhaustive : search::SearchMethod::kTwoStage;
    return options_.search == search::SearchKind::kTwoStage ? search::SearchMethod::kTwoStage : search::SearchMethod::kExhaustive;
  }
  std::string SearchName() const {
    return Cascade() ? "cascade" : search::SearchMethodName(Chosen());
  }

  const std::string name_, path_;
  const MethodOptions options_;
  std::shared_ptr<model::EnergyNet> net_;
  std::vector<std::shared_ptr<model::EnergyNet>> partners_;  // options_.ensemble_with
  const bev::BevRenderer renderer_;
  localize::DensePool proposals_;  // the cascade's: proposal_model, then proposal_ensemble_with
};

class CannyMethod final : public Method {
 public:
  explicit CannyMethod(const MethodOptions& options)
      : options_(options), energy_(model::CannyEnergyOptions{options.tile_px}), renderer_(RendererOptions(options)) {}
  const std::string& name() const override { return name_; }
  std::string description() const override {
    return std::string("nothing learned (Canny edges, normalised correlation, ") +
           (options_.search == search::SearchKind::kTwoStage ? "two-stage" : "exhaustive") + " search)";
  }
  Answer Localize(const Query& q) override {
    localize::ModelPoseEnergy energy(energy_, renderer_, q.cloud, model::ImageToTensor(q.map_rgb), options_.batch);
    // Dense, so exhaustive by default; the two-stage search when asked (its speed/accuracy sweep).
    const search::SearchMethod method =
        options_.search == search::SearchKind::kTwoStage ? search::SearchMethod::kTwoStage : search::SearchMethod::kExhaustive;
    Answer a;
    a.search = search::SearchMethodName(method);
    a.result = search::SearchEnergies([&energy](const std::vector<search::GridPose>& p) { return energy(p); }, q.grid,
                                      BaseSearch(options_, q, method));
    a.temperature = kCannyTemperature;
    a.confidence = search::ComputePosterior(a.result, options_.mpp, a.temperature).confidence;
    return a;
  }

 private:
  static bev::BevOptions RendererOptions(const MethodOptions& o) {
    bev::BevOptions b;
    b.size_px = o.tile_px;
    b.mpp = o.mpp;
    return b;
  }
  const std::string name_ = "canny";
  const MethodOptions options_;
  model::CannyEnergy energy_;
  const bev::BevRenderer renderer_;
};

class RandomMethod final : public Method {
 public:
  const std::string& name() const override { return name_; }
  std::string description() const override { return "a uniformly random pose of the search space (seeded)"; }
  Answer Localize(const Query& q) override {
    std::mt19937_64 rng(q.seed);
    const auto pick = [&rng](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
    const int x = pick(q.grid.x_min(), q.grid.x_max()), y = pick(q.grid.y_min(), q.grid.y_max());
    const int h = pick(0, q.grid.num_headings() - 1);
    Answer a;
    a.search = "none";
    a.result.scored.push_back({x, y, q.grid.HeadingDeg(h), 0.0f, static_cast<float>(q.grid.size())});
    a.result.pairs_scored = 0;
    a.result.grid_size = q.grid.size();
    search::SetBest(&a.result);
    a.confidence = 1.0 / static_cast<double>(q.grid.size());
    return a;
  }

 private:
  const std::string name_ = "random";
};

}  // namespace

namespace {

/// Each method of the table, in the paper's order: whether it learns, and how its model is
/// trained (empty: a model of arch NAME).
struct MethodEntry {
  const char* name;
  bool learned;
  const char* train_command;
};

const std::vector<MethodEntry>& MethodTable() {
  static const std::vector<MethodEntry> table{
      {"default", true, ""},
      {"ecml-ct", true, ""},
      {"ecml-cnn", true, ""},
      {"siamese", true, ""},
      {"rsl", true, "arch rsl, loss generator-l1, configs/rsl-cpu-budget.yaml"},
      {"canny", false, ""},
      {"classifier", true, "arch classifier, loss bce, configs/classifier-cpu-budget.yaml"},
      {"random", false, ""}};
  return table;
}

const MethodEntry* FindMethod(const std::string& name) {
  for (const MethodEntry& e : MethodTable())
    if (name == e.name) return &e;
  return nullptr;
}

}  // namespace

const std::vector<std::string>& KnownMethods() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const MethodEntry& e : MethodTable()) n.push_back(e.name);
    return n;
  }();
  return names;
}

bool IsLearned(const std::string& name) {
  const MethodEntry* e = FindMethod(name);
  return !e || e->learned;
}

std::string NoModelReason(const std::string& name) {
  if (name == "default")
    return "no model: `ecml localize`'s default needs the shipped models/siamese.ecml (or give `models` default=FILE)";
  const MethodEntry* e = FindMethod(name);
  const std::string train = e && *e->train_command ? e->train_command : "arch " + name;
  return "no model: give `models` " + name + "=FILE (train one: " + train + ")";
}

std::unique_ptr<Method> MakeModelMethod(const std::string& name, const std::string& model_path,
                                        const MethodOptions& options) {
  return std::make_unique<ModelMethod>(name, model_path, options);
}

std::unique_ptr<Method> MakeCannyMethod(const MethodOptions& options) { return std::make_unique<CannyMethod>(options); }

std::unique_ptr<Method> MakeRandomMethod() { return std::make_unique<RandomMethod>(); }

}  // namespace ecml::eval
