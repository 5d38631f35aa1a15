#pragma once
/// The stages of `ecml bench`'s query timing (bench_queries.cpp): the models, the machine's
/// rates, each search timed over the queries, the figures of the report.
#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "bench_parts.h"
#include "ecml/bev/bev_renderer.h"
#include "ecml/localize/ensemble.h"

namespace ecml::app {

/// The models of every search: the CCT scorer, the dense proposal model, and ecml localize's
/// default search ("default"), as localize builds it: the proposal model pooled with the shipped
/// partner (or --ensemble-with), each at the default's views (or --test-time-turns), over every
/// pose, in the fast precision. With --ensemble-with or --test-time-turns it is reported as
/// "ensemble" too. Made in place: the members read through the pool's renderers.
struct BenchModels {
  explicit BenchModels(const BenchArgs& a);
  std::shared_ptr<model::EnergyNet> scorer, proposal;
  const bev::BevRenderer scorer_renderer, proposal_renderer;
  std::vector<std::shared_ptr<model::EnergyNet>> nets;  // the pool's
  localize::Ensemble pool;
  std::vector<localize::EnsembleMember> members;
  std::vector<std::string> files;  // the pool's partners
  int turns = 1;
  bool custom = false;  // --ensemble-with, --test-time-turns or --test-time-mirror given
};

/// Each search's seconds and errors over the queries.
struct QueryTimes {
  std::vector<double> t_default, t_cascade, t_two_stage, t_dense, t_exhaustive, refine_pairs;
  std::vector<double> default_error, cascade_error, dense_error;
  int agree = 0;  // exhaustive CCT queries whose pose the default found too
};

/// The machine's bound and the CCT's scoring rates; then every model in the fast precision, with
/// the dense models' template turn.
nlohmann::json MachineRates(BenchModels& m, const BenchArgs& a, int threads);

QueryTimes TimeQueries(const BenchArgs& a, BenchModels& m, const std::vector<Query>& queries);

/// The medians of each search into `j`, the exhaustive CCT estimated from the measured rate when
/// it was not run, and the scene and models they ran on.
void AddQueryFigures(const BenchArgs& a, const BenchModels& m, const std::vector<Query>& queries, const QueryTimes& t,
                     nlohmann::json& j);

}  // namespace ecml::app
