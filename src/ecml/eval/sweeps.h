#pragma once
/// Sweeps of `ecml eval --sweep`: the protocol re-run on its first waypoints with one setting
/// varied, for the paper's speed/accuracy and robustness figures:
///   map-size       error against the side of the search map (96 ... 384 px where the data allows)
///   heading-noise  error against the compass error (0 ... 30 deg)
///   two-stage      error against time of the two-stage search over m in 1..8, n in 1..4 (Fig. 3);
///                  each waypoint's poses scored once, exhaustively, and the 32 settings replayed
///                  from those energies (the same search code: the same answers), their times
///                  their pairs x the exhaustive search's seconds per pair; or each setting run
///                  live (EvalOptions::sweep_two_stage_live)
///   cascade        error against time of the cascade over N proposals (1 ... 24)
#include <vector>

#include "ecml/eval/evaluation.h"

namespace ecml::eval {

/// The names --sweep accepts.
const std::vector<std::string>& KnownSweeps();

/// Runs options.sweeps with options.sweep_method (or the default one of `result`). Throws
/// ecml::Error for an unknown sweep or a method the sweep cannot vary.
std::vector<Sweep> RunSweeps(const EvalOptions& options, const EvalResult& result);

}  // namespace ecml::eval
