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
#include <optional>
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
  /// Also track the first this many drives of each fold's test place (`ecml track` with the
  /// fold's `default` model, the one-shot search of every frame beside it): the "Tracked along
  /// drives" table. 0: none. Routes are not tracked.
  int tracked_drives = 0;
};

/// One fold's drives tracked (ProtocolRunOptions::tracked_drives), over the frames from the tenth
/// of each drive on: errors in pixels of the working grid.
struct TrackedFold {
  std::size_t drives = 0;
  std::vector<double> tracked_px, one_shot_px;  ///< the same frames, in drive order
  /// Frames of the drives whose one-shot median is within 5 px, tracked.
  std::vector<double> tracked_where_one_shot_good_px;
  std::size_t wrong = 0, wrong_flagged = 0, good = 0, good_flagged = 0;  ///< tracked > 10 px; not `reliable`
  double seconds = 0;
};

struct FoldResult {
  Fold fold;
  std::string held_out;  ///< how the test place is kept from training, in words
  eval::EvalResult result;
  std::optional<TrackedFold> tracked;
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
