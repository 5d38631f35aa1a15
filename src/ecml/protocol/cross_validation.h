#pragma once
/// Running a protocol (protocol_spec.h): each fold's test place is prepared and evaluated by
/// `ecml eval` (eval::RunEvaluation) into DIR/FOLD/, then one report over every fold:
///   table.md, table.csv   a row per fold and method, the worst fold of each method (over the
///                         validation and test folds of prepared worlds; a real route is a row of
///                         its own), how each fold is held out, and (table.md) the lost detection
///                         with the thresholds in use and with thresholds calibrated on the
///                         validation folds (eval/calibration.h), replayed on every fold
///   report.html           the same, linking each fold's own report
#include <map>
#include <string>
#include <vector>

#include "ecml/eval/evaluation.h"
#include "ecml/protocol/protocol_spec.h"

namespace ecml::protocol {

struct ProtocolRunOptions {
  /// What every fold's evaluation shares: methods, models, search, threads, reliability; its
  /// protocol, sources and report folder are the fold's.
  eval::EvalOptions eval;
  std::vector<std::string> folds;  ///< fold names to run, in the protocol's order; empty: all
  /// Per fold, method -> model file, in place of eval.models (a model trained without that
  /// fold's test place). A fold's own `default` model is the whole default: no partners.
  std::map<std::string, std::map<std::string, std::string>> fold_models;
  std::string report_dir;
};

struct FoldResult {
  Fold fold;
  std::string held_out;  ///< how the test place is kept from training, in words
  eval::EvalResult result;
};

struct ProtocolResult {
  std::string protocol;  ///< the spec's name
  search::ReliabilityThresholds reliability;  ///< the lost detection's thresholds in use
  std::vector<FoldResult> folds;
  double seconds = 0;
};

/// Runs the folds and writes the report. Throws ecml::Error for bad input (an unknown fold, a
/// fold model for a method not run, a gap smaller than the protocol allows in the written crops).
ProtocolResult RunProtocol(const ProtocolSpec& spec, const ProtocolRunOptions& options);

/// The worst fold of `method` among `result`'s folds of prepared worlds (not routes) and roles
/// `roles`: the largest mean error. nullptr when no such fold ran the method.
const FoldResult* WorstFold(const ProtocolSpec& spec, const ProtocolResult& result, const std::string& method,
                            const std::vector<FoldRole>& roles);

/// The markdown of the protocol's table (what DIR/table.md holds).
std::string ProtocolTableMarkdown(const ProtocolSpec& spec, const ProtocolResult& result);

}  // namespace ecml::protocol
