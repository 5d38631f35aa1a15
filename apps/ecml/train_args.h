#pragma once
/// `ecml train`'s arguments, and the flags that bind to them (train_flags.cpp).
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "protocol_flags.h"
#include "ecml/search/cascade.h"
#include "ecml/train/distributed.h"
#include "ecml/train/train_config.h"

namespace ecml::app {

/// What `ecml train` was asked: the data, the config flags given (applied over --config), the
/// processes, and --evaluate-only's model and search.
struct TrainArgs {
  std::vector<std::string> drives, data_dirs, routes;
  ProtocolArgs protocol;
  std::string fold;
  bool adapt = false;
  std::string map, out, config_file, evaluate_model, evaluate_json, proposal_model, init_from;
  std::vector<std::string> ensemble_with, proposal_ensemble_with;
  int proposal_test_time_turns = 1;
  search::CascadeOptions cascade;
  bool resume = false, no_progress = false;
  int waypoints = 100;
  train::DistOptions dist;  // flag values; torchrun's environment fills the ones not given
  CLI::Option *rank_flag = nullptr, *world_flag = nullptr, *local_rank_flag = nullptr, *addr_flag = nullptr,
              *port_flag = nullptr, *threads_flag = nullptr;
  int nproc = 0;
  train::TrainConfig flags;  // holds the flag values; only flags given on the command line are applied
  std::vector<std::pair<CLI::Option*, std::function<void(train::TrainConfig&)>>> overrides;
  std::string command_line;
};

/// Registers every flag of `ecml train` on `cmd`, bound to `a`, in their groups.
void AddTrainFlags(CLI::App* cmd, TrainArgs* a);

}  // namespace ecml::app
