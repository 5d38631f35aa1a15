#include "bench_queries.h"

#include <algorithm>
#include <cmath>

#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/localize/localize.h"
#include "ecml/model/model_file.h"

namespace ecml::app {
using nlohmann::json;

BenchModels::BenchModels(const BenchArgs& a)
    : scorer(LoadOrCreate(a.model, "ecml-ct")),
      proposal(LoadOrCreate(a.proposal_model, "siamese")),
      scorer_renderer(model::BevOptionsFor(scorer->spec())),
      proposal_renderer(model::BevOptionsFor(proposal->spec())) {
  if (scorer->dense()) Fail("--model ", a.model, ": a dense model; the bench's --model is the CCT scorer");
  if (!proposal->dense()) Fail("--proposal-model ", a.proposal_model, ": not a dense model (ecml train --model siamese)");
  const localize::Pool resolved = localize::ResolvePool(a.ensemble_with.empty(), a.ensemble_with, a.test_time_turns,
                                                       /*dense=*/true, "--ensemble-with");
  files = resolved.files;
  turns = resolved.test_time_turns;
  custom = !a.ensemble_with.empty() || a.test_time_turns > 0 || a.test_time_mirror;
  // A copy of the proposal model of its own: the pool runs in the fast precision, "dense" and
  // the cascade's proposals in the proposal model's.
  nets.push_back(LoadOrCreate(a.proposal_model, "siamese"));
  pool.Add(*nets[0], a.proposal_model);
  for (const std::string& file : files) {
    auto net = model::LoadModelFile(file, torch::kCPU);
    net->train(false);
    if (!net->dense()) Fail("--ensemble-with ", file, ": not a dense model (ecml train --model siamese)");
    pool.Add(*net, file);
    nets.push_back(std::move(net));
  }
  members = pool.Views(turns, a.test_time_mirror);
}


json MachineRates(BenchModels& m, const BenchArgs& a, int threads) {
  json j;
  const bool has_bf16 = ThisCpu().bf16;
  j["cpu"] = ThisCpu().name;
  j["cpu_detail"] = ThisCpu().Describe();  // ISA and family/model: "AMD EPYC" alone names several CPUs
  j["threads"] = threads;
  // The bound is the fast precision's GEMM rate: where bf16 is emulated (no AMX, no
  // AVX512-BF16) LibTorch's bf16 GEMM ran at 2 GFLOP/s (AMD EPYC, avx2, family 23), which bounds
  // nothing ecml runs there; it then times the fp32 GEMM, and bf16_gemm_tflops is null.
  const double tflops = GemmTflops(has_bf16 ? torch::kBFloat16 : torch::kFloat32);
  j["bf16_gemm_tflops"] = has_bf16 ? json(tflops) : json(nullptr);
  j["gemm"] = {{"dtype", has_bf16 ? "bf16" : "fp32"}, {"tflops", tflops}};
  j["bound_pairs_per_s"] = tflops * 1e12 / 0.34e9;
  const model::Precision fast = has_bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32;
  j["fast_precision"] = has_bf16 ? "bf16" : "fp32";
  j["pairs_per_s"] = {{"fp32", PairsPerSecond(*m.scorer, model::Precision::kFloat32, a.rate_side)},
                      {"fast", PairsPerSecond(*m.scorer, fast, a.rate_side)}};
  m.scorer->set_precision(fast);
  for (auto& net : m.nets) net->set_precision(fast);  // as ecml localize's auto precision
  m.proposal->set_template_turn_deg(a.template_turn_deg);
  for (auto& net : m.nets) net->set_template_turn_deg(a.template_turn_deg);
  j["template_turn_deg"] = a.template_turn_deg;
  return j;
}


QueryTimes TimeQueries(const BenchArgs& a, BenchModels& m, const std::vector<Query>& queries) {
  const auto wants = [&a](BenchSearch s) { return std::find(a.searches.begin(), a.searches.end(), s) != a.searches.end(); };
  QueryTimes t;
  ProgressBar bar("bench queries", queries.size(), "queries", !a.no_progress);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Query& q = queries[i];
    search::SearchOptions options;
    options.headings = search::HeadingRange{q.prior_deg, a.heading_tolerance_deg};
    search::CascadeOptions c = a.cascade;
    c.proposal_temperature = m.proposal->spec().temperature;
    const auto error_px = [&q](const search::SearchResult& r) {
      return std::hypot(r.best.x_px - q.truth->x, r.best.y_px - q.truth->y);
    };
    search::SearchResult pooled;
    if (wants(BenchSearch::kDefault) || static_cast<int>(i) < a.exhaustive_queries) {
      options.method = search::SearchMethod::kExhaustive;
      pooled = localize::LocalizeEnsemble(m.members, q.cloud, q.map, options);
      t.t_default.push_back(pooled.seconds);
      if (q.truth) t.default_error.push_back(error_px(pooled));
    }
    if (wants(BenchSearch::kCascade)) {
      const search::CascadeResult cascade = localize::LocalizeCascade(*m.proposal, m.proposal_renderer, *m.scorer,
                                                                      m.scorer_renderer, q.cloud, q.map, options, c);
      t.t_cascade.push_back(cascade.result.seconds);
      t.refine_pairs.push_back(static_cast<double>(cascade.stages.back().pairs));
      if (q.truth) t.cascade_error.push_back(error_px(cascade.result));
    }
    if (wants(BenchSearch::kDense)) {
      options.method = search::SearchMethod::kExhaustive;
      const search::SearchResult dense = localize::Localize(*m.proposal, m.proposal_renderer, q.cloud, q.map, options);
      t.t_dense.push_back(dense.seconds);
      if (q.truth) t.dense_error.push_back(error_px(dense));
    }
    if (wants(BenchSearch::kTwoStage)) {
      options.method = search::SearchMethod::kTwoStage;  // the paper's m = 3, n = 2 deg, k = 10
      t.t_two_stage.push_back(localize::Localize(*m.scorer, m.scorer_renderer, q.cloud, q.map, options).seconds);
    }
    if (static_cast<int>(i) < a.exhaustive_queries) {
      options.method = search::SearchMethod::kExhaustive;
      const search::SearchResult ex = localize::Localize(*m.scorer, m.scorer_renderer, q.cloud, q.map, options);
      t.t_exhaustive.push_back(ex.seconds);
      t.agree += Agree(pooled, ex);
    }
    bar.Advance(1);
  }
  bar.Finish();
  return t;
}

void AddQueryFigures(const BenchArgs& a, const BenchModels& m, const std::vector<Query>& queries, const QueryTimes& t,
                     json& j) {
  const search::PoseGrid grid(queries[0].map.width(), queries[0].map.height(), m.scorer->tile_px(),
                              search::HeadingRange{0.0, a.heading_tolerance_deg});
  const double fast_rate = j["pairs_per_s"]["fast"].get<double>();
  const auto median_or_null = [](const std::vector<double>& v) { return v.empty() ? json(nullptr) : json(Median(v)); };
  j["query_s"] = {{"default", median_or_null(t.t_default)}, {"cascade", median_or_null(t.t_cascade)},
                  {"two_stage", median_or_null(t.t_two_stage)}, {"dense", median_or_null(t.t_dense)},
                  {"ensemble", m.custom ? median_or_null(t.t_default) : json(nullptr)}};
  if (t.t_exhaustive.empty()) {
    // Not run (it takes grid size / rate): the estimate from the measured rate, marked as such.
    j["query_s"]["exhaustive"] = static_cast<double>(grid.size()) / fast_rate;
    j["exhaustive_estimated"] = true;
    j["agreement_with_exhaustive"] = nullptr;
  } else {
    j["query_s"]["exhaustive"] = Median(t.t_exhaustive);
    j["exhaustive_estimated"] = false;
    j["agreement_with_exhaustive"] = static_cast<double>(t.agree) / static_cast<double>(t.t_exhaustive.size());
  }
  j["speedup_default_vs_two_stage"] =
      t.t_two_stage.empty() || t.t_default.empty() ? json(nullptr) : json(Median(t.t_two_stage) / Median(t.t_default));
  j["speedup_default_vs_exhaustive"] =
      t.t_default.empty() ? json(nullptr) : json(j["query_s"]["exhaustive"].get<double>() / Median(t.t_default));
  j["default_refine_pairs"] = t.t_default.empty() ? json(nullptr) : json(0);  // the default scores no CCT pair
  j["cascade_refine_pairs"] = median_or_null(t.refine_pairs);
  j["cascade"] = {{"proposals", a.cascade.proposals}, {"radius_px", a.cascade.radius_px},
                  {"radius_deg", a.cascade.radius_deg}, {"nms_px", a.cascade.nms_px}};
  j["queries"] = queries.size();
  j["map_px"] = {queries[0].map.width(), queries[0].map.height()};
  j["headings"] = grid.num_headings();
  j["grid_poses"] = grid.size();
  j["models"] = {{"scorer", a.model.empty() ? "untrained ecml-ct" : a.model},
                 {"proposal", a.proposal_model.empty() ? "untrained siamese" : a.proposal_model},
                 {"ensemble_with", m.files},
                 {"test_time_turns", m.turns},
                 {"test_time_mirror", a.test_time_mirror}};
  j["median_error_px"] = {{"default", median_or_null(t.default_error)}, {"cascade", median_or_null(t.cascade_error)},
                          {"dense", median_or_null(t.dense_error)},
                          {"ensemble", m.custom ? median_or_null(t.default_error) : json(nullptr)}};
}

}  // namespace ecml::app
