#include "ecml/eval/sweeps.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>

#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/search/posterior.h"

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

/// `m` for a search other than the cascade: without the cascade's proposals (which only it takes).
MethodOptions WithoutCascade(MethodOptions m) {
  m.proposal_ensemble_with.clear();
  return m;
}

std::string Int(double v) { return std::to_string(static_cast<long long>(std::lround(v))); }

/// A pose as a key: its pixel corner and its heading in thousandths of a degree.
std::uint64_t PoseKey(int x_px, int y_px, double heading_deg) {
  const auto field = [](long long v, int bits) { return static_cast<std::uint64_t>(v) & ((std::uint64_t{1} << bits) - 1); };
  return field(x_px, 20) << 44 | field(y_px, 20) << 24 | field(std::llround(heading_deg * 1000.0) + 8'000'000, 24);
}

/// The energy of every pose of one waypoint, from one exhaustive search of the swept method.
struct EnergyVolume {
  std::unordered_map<std::uint64_t, float> energy;
  double seconds_per_pair = 0;  ///< the exhaustive search's wall time over its pairs
  double temperature = 0;       ///< of its posterior
};

/// The two-stage search at one (m, n) replayed from each waypoint's EnergyVolume instead of
/// scoring its poses again: the same search code over the same energies, so the same poses, best
/// pose and confidence as a live run, in a fraction of the time. Its time is its pairs times the
/// exhaustive search's seconds per pair (Answer::seconds_estimate). Volumes are shared by every
/// setting and made on the first query of each waypoint (keyed by the query's seed).
class TwoStageReplay final : public Method {
 public:
  TwoStageReplay(Method& exhaustive, std::map<std::uint64_t, EnergyVolume>& volumes, const MethodOptions& options)
      : exhaustive_(exhaustive), volumes_(volumes), options_(options) {}
  const std::string& name() const override { return exhaustive_.name(); }
  std::string description() const override { return exhaustive_.description() + ", two-stage replayed"; }

  Answer Localize(const Query& q) override {
    auto it = volumes_.find(q.seed);
    if (it == volumes_.end()) it = volumes_.emplace(q.seed, Score(q)).first;
    const EnergyVolume& v = it->second;
    const search::SearchOptions s = BaseSearch(options_, q, search::SearchMethod::kTwoStage);
    const auto energy = [&v](const std::vector<search::GridPose>& poses) {
      std::vector<float> e;
      e.reserve(poses.size());
      for (const search::GridPose& p : poses) {
        const auto found = v.energy.find(PoseKey(p.x_px, p.y_px, p.heading_deg));
        ECML_CHECK(found != v.energy.end(), "two-stage replay: pose (", p.x_px, ", ", p.y_px, ", ", p.heading_deg,
                   " deg) not in the exhaustive search");
        e.push_back(found->second);
      }
      return e;
    };
    Answer a;
    a.search = "two-stage";
    a.result = search::SearchEnergies(energy, q.grid, s);
    a.temperature = v.temperature;
    if (a.temperature > 0) a.confidence = search::ComputePosterior(a.result, options_.mpp, a.temperature).confidence;
    a.seconds_estimate = std::max(1e-9, v.seconds_per_pair * static_cast<double>(a.result.pairs_scored));
    return a;
  }

 private:
  EnergyVolume Score(const Query& q) {
    const auto start = std::chrono::steady_clock::now();
    Answer a = exhaustive_.Localize(q);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (a.result.sums || a.result.scored.size() != q.grid.size())
      Fail("`sweeps` two-stage: ", exhaustive_.name(), "'s exhaustive search kept ", a.result.scored.size(), " of the ",
           q.grid.size(), " poses, so its settings cannot be replayed: use `sweep_two_stage_live`");
    EnergyVolume v;
    v.energy.reserve(a.result.scored.size());
    for (const search::ScoredPose& p : a.result.scored) v.energy[PoseKey(p.x_px, p.y_px, p.heading_deg)] = p.energy;
    v.seconds_per_pair = seconds / static_cast<double>(std::max<std::size_t>(1, a.result.pairs_scored));
    v.temperature = a.temperature;
    return v;
  }

  Method& exhaustive_;
  std::map<std::uint64_t, EnergyVolume>& volumes_;
  MethodOptions options_;
};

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
          MethodOptions mo = WithoutCascade(o.method);
          mo.search = search::SearchKind::kTwoStage;
          mo.stride_px = m, mo.stride_deg = n;
          add(o.protocol, mo, "m=" + Int(m) + " n=" + Int(n), m, n);
        }
    } else {  // cascade
      sweep.x_label = "seconds per query";
      for (int proposals : {1, 3, 6, 12, 24}) {
        MethodOptions mo = o.method;
        mo.search = search::SearchKind::kCascade;
        mo.cascade.proposals = proposals;
        add(o.protocol, mo, "N=" + Int(proposals), proposals, 0);
      }
    }
    ProgressBar bar("sweep " + sweep_name, settings.size() * static_cast<std::size_t>(o.sweep_waypoints), "queries",
                    o.progress);
    const auto make = [&](const MethodOptions& m) {
      EvalOptions eo = o;
      eo.method = m;
      std::string why_not;
      std::unique_ptr<Method> method = MakeMethod(name, eo, &why_not);
      if (!method) Fail("`sweeps` ", sweep_name, ": method ", name, ": ", why_not);
      return method;
    };
    // The two-stage settings replayed from one exhaustive search per waypoint (TwoStageReplay).
    const bool replay = sweep_name == "two-stage" && !o.sweep_two_stage_live;
    std::unique_ptr<Method> exhaustive;
    std::map<std::uint64_t, EnergyVolume> volumes;
    if (replay) {
      MethodOptions m = WithoutCascade(o.method);
      m.search = search::SearchKind::kExhaustive;
      exhaustive = make(m);
      sweep.note = "each waypoint's poses scored once by an exhaustive search and every setting replayed from those "
                   "energies; a setting's time is its pairs times the exhaustive search's seconds per pair";
    }
    for (std::size_t i = 0; i < settings.size(); ++i) {
      std::unique_ptr<Method> method =
          replay ? std::make_unique<TwoStageReplay>(*exhaustive, volumes, settings[i].second) : make(settings[i].second);
      points[i].summary = RunPoint(*method, data, settings[i].first, o.sweep_waypoints, bar);
      sweep.points.push_back(points[i]);
    }
    bar.Finish();
    sweeps.push_back(std::move(sweep));
  }
  return sweeps;
}

}  // namespace ecml::eval
