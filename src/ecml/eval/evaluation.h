#pragma once
/// `ecml eval`: the paper's experiment (Table I) on any drives with maps, every method on the
/// same waypoints, maps and priors:
///   data = LoadTrainingData(sources)               frames with a whole map around them
///   waypoints = PlanWaypoints(data, protocol)      seeded crops and compass priors
///   for each method, waypoint: Localize -> WaypointResult (appended to DIR/runs/METHOD.jsonl)
///   WriteReport(DIR, rows)                         table.md/csv, figures, report.html
/// Interrupted runs continue with `resume`: the waypoints in DIR/runs are kept.
#include <map>
#include <string>
#include <vector>

#include "ecml/eval/methods.h"
#include "ecml/eval/protocol.h"
#include "ecml/eval/summary.h"
#include "ecml/search/reliability.h"

namespace ecml::eval {

struct EvalOptions {
  EvalProtocol protocol;
  std::vector<train::DriveSource> sources;       ///< the test drives and their maps
  std::vector<std::string> methods;              ///< names of KnownMethods(), in table order
  std::map<std::string, std::string> models;     ///< method -> model file (learned methods)
  MethodOptions method;                          ///< search and precision of model methods
  /// The `default` method (`ecml localize` with its defaults): models["default"] pooled with these
  /// files, every model at `default_test_time_turns` views; `method`'s search and precision.
  std::vector<std::string> default_ensemble_with;
  int default_test_time_turns = 1;
  std::string report_dir;
  bool resume = false;    ///< keep the waypoints already in report_dir/runs
  bool progress = true;
  int examples = 6;       ///< the first waypoints drawn (map, boxes, energy) per method
  int threads = 2;
  std::string command_line;  ///< recorded in the report
  search::ReliabilityThresholds reliability;  ///< lost detection, as `ecml localize` does it
  // Sweeps (eval/sweeps.h): the protocol re-run with one setting varied (not resumable).
  std::vector<std::string> sweeps;  ///< map-size, heading-noise, two-stage, cascade
  std::string sweep_method;         ///< default: the first learned method that ran, else canny
  int sweep_waypoints = 10;         ///< the first waypoints of the plan, per sweep point
  /// The two-stage sweep runs every setting live; by default it scores each waypoint's poses once
  /// (an exhaustive search) and replays every setting from those energies (eval/sweeps.h).
  bool sweep_two_stage_live = false;
};

/// One row of Table I.
struct MethodRow {
  std::string name;
  std::string description;  ///< model file and search, or why it was skipped
  bool ran = false;         ///< false: skipped (no model), with `description` saying why
  std::vector<WaypointResult> results;
  MethodSummary summary;
};

/// One setting of a sweep and the method's numbers under it.
struct SweepPoint {
  std::string label;  ///< e.g. "m=3 n=2"
  double x = 0;       ///< the varied value (map px, noise deg, m, N)
  double group = 0;   ///< a second value that groups points into series (two-stage: n)
  MethodSummary summary;
};

struct Sweep {
  std::string name, method, x_label, group_label;
  std::string note;  ///< how its times were taken, when not by the clock of each run
  std::vector<SweepPoint> points;
};

struct EvalResult {
  EvalProtocol protocol;
  int waypoints = 0;                 ///< planned
  std::vector<std::string> sources;  ///< "drive @ map"
  std::vector<MethodRow> rows;
  std::vector<Sweep> sweeps;
  double seconds = 0;
};

/// Runs the evaluation and writes the report. Throws ecml::Error for bad input (unknown method,
/// unreadable data or model, a report folder from another protocol under `resume`).
EvalResult RunEvaluation(const EvalOptions& options);

/// One waypoint with `method`: the search, its errors against the truth, the expected tile's
/// SSIM / PSNR; the pictures of it into `examples_dir` unless empty. A scan that cannot be
/// localized gives a skipped result (with the reason), not an error. A fix with a posterior is
/// assessed as `ecml localize` would (search::AssessReliability with `reliability`).
WaypointResult EvaluateWaypoint(Method& method, const train::TrainingData& data, const Waypoint& waypoint,
                                const EvalProtocol& protocol, const std::string& examples_dir,
                                const search::ReliabilityThresholds& reliability = {});

/// The method `name` as `options` configure it; nullptr with the reason in `why_not` when a
/// learned method has no model file. Throws ecml::Error when a given model cannot be used.
std::unique_ptr<Method> MakeMethod(const std::string& name, const EvalOptions& options, std::string* why_not);

/// The JSON line of one waypoint result (DIR/runs/METHOD.jsonl) and back.
std::string ResultToJsonLine(const WaypointResult& r);
WaypointResult ResultFromJsonLine(const std::string& line);

}  // namespace ecml::eval
