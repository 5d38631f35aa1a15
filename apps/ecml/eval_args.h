#pragma once
/// `ecml eval`'s arguments, and the flags that bind to them (eval_flags.cpp).
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "protocol_flags.h"
#include "ecml/eval/evaluation.h"

namespace ecml::app {

/// What `ecml eval` was asked: the data or the protocol, the methods, the evaluation's options.
struct EvalArgs {
  std::vector<std::string> drives, data_dirs, routes, models, sweeps, fold_models;
  ProtocolArgs protocol;
  std::string folds;
  bool waypoints_given = false;
  std::string map, methods = "default,ecml-ct,ecml-cnn,siamese,rsl,canny,classifier,random";
  eval::EvalOptions options;
  bool no_progress = false;
  int proposal_turns = 0;  // --proposal-test-time-turns; 0: the default
  int tracked_drives = 0;  // --tracked-drives
};

/// Registers every flag of `ecml eval` on `cmd`, bound to `a`, in their groups.
void AddEvalFlags(CLI::App* cmd, EvalArgs* a);

}  // namespace ecml::app
