#pragma once
/// The report of `ecml eval` (--report DIR), readable offline:
///   table.md, table.csv   Table I, one row per method (skipped methods say why); seeded runs
///                         give identical tables (no timing in them)
///   speed.md, speed.csv   wall time and poses scored per query
///   figures/*.png         error histograms (Fig. 5), error CDF, heading errors, reliability
///                         diagram, example montages (Fig. 4: map, true and predicted boxes, energy)
///   report.html           all of it on one page
#include <string>

#include "ecml/eval/evaluation.h"

namespace ecml::eval {

/// Writes every file of the report into `dir` (which exists).
void WriteReport(const std::string& dir, const EvalResult& result, const EvalOptions& options);

/// examples/STEM_pose.png and STEM_energy.png of one method's waypoint: "METHOD_wNNN".
std::string ExampleStem(const std::string& method, int index);

/// The Table I markdown (what table.md holds).
std::string TableMarkdown(const EvalResult& result);

}  // namespace ecml::eval
