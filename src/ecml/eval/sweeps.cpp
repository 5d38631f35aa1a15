#include "ecml/eval/sweeps.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "ecml/core/error.h"
#include "ecml/core/progress.h"

namespace ecml::eval {
namespace {

/// One sweep point: `method` on the first `n` waypoints of `protocol`'s plan over `data`.
MethodSummary RunPoint(Method& method, const train::TrainingData& data, const EvalProtocol& protocol, int n,
                       ProgressBar& bar) {
  EvalProtocol p = protocol;
  p.waypoints = std::max(1, n);
  std::vector<WaypointResult> results;
  for (const Waypoint& w : PlanWaypoints(data, p)) {
    results.push_back(EvaluateWaypoint(method, data, w, p, ""));
    bar.Advance(1);
  }
  return Summarize(results);
}

std::string DefaultMethod(const EvalResult& result) {
  for (const auto& row : result.rows)
    if (row.ran && IsLearned(row.name)) return row.name;
  return "canny";
}

std::string Int(double v) { return std::to_string(static_cast<long long>(std::lround(v))); }

}  // namespace

const std::vector<std::string>& KnownSweeps() {
  static const std::vector<std::string> names{"map-size", "heading-noise", "two-stage", "cascade"};
  return names;
}

std::vector<Sweep> RunSweeps(const EvalOptions& o, const EvalResult& result) {
  for (const auto& s : o.sweeps)
    if (std::find(KnownSweeps().begin(), KnownSweeps().end(), s) == KnownSweeps().end())
      Fail("`sweeps`: unknown sweep '", s, "' (known: map-size, heading-noise, two-stage, cascade)");
  const std::string name = o.sweep_method.empty() ? DefaultMethod(result) : o.sweep_method;
  // The largest map of the map-size sweep decides which frames can be used, for every sweep.
  const std::vector<int> sizes{96, 128, 192, 256, 384};
  const bool sizes_swept = std::find(o.sweeps.begin(), o.sweeps.end(), "map-size") != o.sweeps.end();
  int largest = o.protocol.map_px;
  train::TrainingData data;
  std::vector<int> tries;  // largest first, down to the protocol's own map
  if (sizes_swept)
    for (auto it = sizes.rbegin(); it != sizes.rend(); ++it)
      if (*it > o.protocol.map_px) tries.push_back(*it);
  tries.push_back(o.protocol.map_px);
  for (int side : tries) {
    try {
      data = train::LoadTrainingData(ProtocolDataConfig(o.protocol, o.sources), (side - o.protocol.tile_px) / 2);
      largest = side;
      break;
    } catch (const Error&) {
      if (side == o.protocol.map_px) throw;
    }
  }
  std::vector<Sweep> sweeps;
  for (const auto& sweep_name : o.sweeps) {
    Sweep sweep;
    sweep.name = sweep_name;
    sweep.method = name;
    std::vector<std::pair<EvalProtocol, MethodOptions>> settings;
    std::vector<SweepPoint> points;
    const auto add = [&](const EvalProtocol& p, const MethodOptions& m, const std::string& label, double x, double g) {
      settings.emplace_back(p, m);
      points.push_back({label, x, g, {}});
    };
    if (sweep_name == "map-size") {
      sweep.x_label = "map side, px";
      for (int side : sizes)
        if (side <= largest && side >= o.protocol.tile_px) {
          EvalProtocol p = o.protocol;
          p.map_px = side;
          add(p, o.method, Int(side) + " px", side, 0);
        }
    } else if (sweep_name == "heading-noise") {
      sweep.x_label = "compass error (uniform within +-), deg";
      for (double noise : {0.0, 5.0, 10.0, 20.0, 30.0}) {
        EvalProtocol p = o.protocol;
        p.heading_noise_deg = noise;
        add(p, o.method, "+-" + Int(noise) + " deg", noise, 0);
      }
    } else if (sweep_name == "two-stage") {
      sweep.x_label = "seconds per query";
      sweep.group_label = "n";
      for (int n = 1; n <= 4; ++n)
        for (int m = 1; m <= 8; ++m) {
          MethodOptions mo = o.method;
          mo.search = "two-stage";
          mo.stride_px = m, mo.stride_deg = n;
          add(o.protocol, mo, "m=" + Int(m) + " n=" + Int(n), m, n);
        }
    } else {  // cascade
      sweep.x_label = "seconds per query";
      for (int proposals : {1, 3, 6, 12, 24}) {
        MethodOptions mo = o.method;
        mo.search = "cascade";
        mo.cascade.proposals = proposals;
        add(o.protocol, mo, "N=" + Int(proposals), proposals, 0);
      }
    }
    ProgressBar bar("sweep " + sweep_name, settings.size() * static_cast<std::size_t>(o.sweep_waypoints), "queries",
                    o.progress);
    for (std::size_t i = 0; i < settings.size(); ++i) {
      EvalOptions eo = o;
      eo.method = settings[i].second;
      std::string why_not;
      std::unique_ptr<Method> method = MakeMethod(name, eo, &why_not);
      if (!method) Fail("`sweeps` ", sweep_name, ": method ", name, ": ", why_not);
      points[i].summary = RunPoint(*method, data, settings[i].first, o.sweep_waypoints, bar);
      sweep.points.push_back(points[i]);
    }
    bar.Finish();
    sweeps.push_back(std::move(sweep));
  }
  return sweeps;
}

}  // namespace ecml::eval
