#include "ecml/eval/evaluation.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <unordered_map>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/core/progress.h"
#include "ecml/eval/report.h"
#include "ecml/eval/sweeps.h"
#include "ecml/io/image_io.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/compute.h"
#include "ecml/model/image_tensor.h"
#include "ecml/search/figures.h"
#include "ecml/localize/localize.h"
#include "ecml/search/posterior.h"
#include "ecml/search/reliability.h"
#include "ecml/train/example.h"
#include "ecml/train/tile_metrics.h"
#include "ecml/train/validation.h"

namespace ecml::eval {
namespace fs = std::filesystem;
namespace {

/// The posterior's expected tile (paper Sec. III-C: sum_i beta_i tile_i) over the `keep` most
/// probable positions (headings summed), and the true tile; [3, d, d] each. False for a method
/// without a posterior.
bool ExpectedAndTrueTiles(const Answer& a, const torch::Tensor& map, int d, int truth_cx, int truth_cy,
                          torch::Tensor* expected, torch::Tensor* truth, std::size_t keep = 64) {
  if (a.temperature <= 0 || a.result.scored.size() < 2) return false;
  const std::vector<double> p = search::BoltzmannProbabilities(a.result.scored, a.temperature);
  std::unordered_map<long long, double> mass;
  for (std::size_t i = 0; i < p.size(); ++i)
    mass[static_cast<long long>(a.result.scored[i].y_px) * 100000 + a.result.scored[i].x_px] += p[i];
  std::vector<std::pair<double, long long>> order;
  for (const auto& [key, m] : mass) order.emplace_back(m, key);
  std::sort(order.begin(), order.end(), std::greater<>());
  order.resize(std::min(order.size(), keep));
  const auto tile = [&map, d](long long x, long long y) {
    return map.index({torch::indexing::Slice(), torch::indexing::Slice(y - d / 2, y + d / 2),
                      torch::indexing::Slice(x - d / 2, x + d / 2)});
  };
  torch::Tensor sum = torch::zeros({3, d, d});
  double total = 0;
  for (const auto& [m, key] : order) sum += tile(key % 100000, key / 100000) * m, total += m;
  *expected = sum / std::max(total, 1e-30);
  *truth = tile(truth_cx, truth_cy);
  return true;
}

nlohmann::json ProtocolJson(const EvalOptions& o, const std::vector<Waypoint>& waypoints) {
  nlohmann::json scans = nlohmann::json::array();
  for (const auto& w : waypoints) scans.push_back(w.frame.scan_path);
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& s : o.sources) sources.push_back({{"drive", s.drive}, {"map", s.map}});
  const EvalProtocol& p = o.protocol;
  return {{"waypoints", p.waypoints}, {"map_px", p.map_px}, {"heading_noise_deg", p.heading_noise_deg},
          {"seed", p.seed},           {"tile_px", p.tile_px}, {"mpp", p.mpp},
          {"sources", sources},       {"scans", scans}};
}

/// Under --resume the folder must hold the same protocol; otherwise it is started afresh.
void PrepareReportDir(const EvalOptions& o, const nlohmann::json& protocol) {
  const fs::path dir(o.report_dir), file = dir / "protocol.json";
  if (o.resume && fs::exists(file)) {
    nlohmann::json old;
    try {
      std::ifstream in(file);
      old = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      Fail(file.string(), ": not valid JSON (", e.what(), ")");
    }
    for (const char* key : {"waypoints", "map_px", "heading_noise_deg", "seed", "tile_px", "mpp", "sources", "scans"})
      if (old[key] != protocol[key])
        Fail("`resume`: ", file.string(), " was written for another protocol (its \"", key,
             "\" differs); use another `report_dir` or drop `resume`");
    return;
  }
  fs::remove_all(dir / "runs");
  fs::remove_all(dir / "examples");
  fs::create_directories(dir / "runs");
  fs::create_directories(dir / "examples");
  WriteFileAtomic(file.string(), protocol.dump(2) + "\n");
}

/// Results already in runs/NAME.jsonl (resume); an entry must match the planned waypoint.
std::map<int, WaypointResult> ReadDone(const fs::path& file, const std::vector<Waypoint>& waypoints) {
  std::map<int, WaypointResult> done;
  if (!fs::exists(file)) return done;
  std::ifstream in(file);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    WaypointResult r;
    try {
      r = ResultFromJsonLine(line);
    } catch (const std::exception& e) {
      // A line cut by an interruption is the last one; it is simply redone.
      log::Warn(file, ":", number, ": unreadable (", e.what(), "); that waypoint is redone");
      continue;
    }
    if (r.index < 0 || r.index >= static_cast<int>(waypoints.size()) ||
        r.scan != waypoints[static_cast<std::size_t>(r.index)].frame.scan_path)
      Fail(file.string(), ":", number, ": waypoint ", r.index, " is not this protocol's (scan ", r.scan, ")");
    done[r.index] = r;
  }
  return done;
}

void WriteExamples(const fs::path& dir, const std::string& method, const Waypoint& w, const Image& map_rgb,
                   const PointCloud& cloud, const Answer& a, const EvalProtocol& p) {
  bev::BevOptions b;
  b.size_px = p.tile_px;
  b.mpp = p.mpp;
  const bev::BevRenderer renderer(b);
  const Image bev = renderer.Render(cloud, a.result.best.heading_rad);
  const std::string stem = ExampleStem(method, w.index);
  io::WriteImage((dir / (stem + "_pose.png")).string(),
                 search::PoseOverlay(map_rgb, bev, a.result.best, PixelXY{w.truth_x_px, w.truth_y_px}));
  if (a.result.scored.size() > 1)
    io::WriteImage((dir / (stem + "_energy.png")).string(), search::EnergyHeatmap(a.result, map_rgb));
}

}  // namespace

WaypointResult EvaluateWaypoint(Method& method, const train::TrainingData& data, const Waypoint& w,
                                const EvalProtocol& protocol, const std::string& examples_dir,
                                const search::ReliabilityThresholds& reliability) {
  WaypointResult r;
  r.index = w.index;
  r.scan = w.frame.scan_path;
  r.truth_x_px = w.truth_x_px, r.truth_y_px = w.truth_y_px, r.truth_deg = w.truth_deg, r.prior_deg = w.prior_deg;
  const Image map_rgb = WaypointMap(data, w);
  const search::PoseGrid grid = WaypointGrid(w, protocol);
  r.random_error_px = train::RandomErrorPx(grid, w.truth_x_px, w.truth_y_px);
  search::HeadingRange headings;
  headings.prior_deg = w.prior_deg;
  headings.tolerance_deg = protocol.heading_noise_deg;
  Answer a;
  PointCloud cloud;
  try {
    cloud = io::ReadPointCloud(w.frame.scan_path);
    const Query q{cloud, map_rgb, grid, headings, train::MixSeed(protocol.seed, 7, static_cast<std::uint64_t>(w.index))};
    const auto start = std::chrono::steady_clock::now();
    a = method.Localize(q);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (a.seconds_estimate > 0) r.seconds = a.seconds_estimate;
  } catch (const Error& e) {
    // A scan without a point above the BEV threshold cannot be localized by any method.
    r.skipped = true;
    r.skip_reason = e.what();
    return r;
  }
  r.x_px = a.result.best.x_px, r.y_px = a.result.best.y_px, r.heading_deg = RadToDeg(a.result.best.heading_rad);
  r.error_x_px = std::abs(r.x_px - w.truth_x_px);
  r.error_y_px = std::abs(r.y_px - w.truth_y_px);
  r.error_px = std::hypot(r.error_x_px, r.error_y_px);
  r.error_deg = std::abs(WrapDeg(r.heading_deg - w.truth_deg));
  r.confidence = a.confidence;
  r.pairs = static_cast<long long>(a.result.pairs_scored);
  torch::Tensor expected, truth;
  if (ExpectedAndTrueTiles(a, model::ImageToTensor(map_rgb), protocol.tile_px, w.frame.cx - w.x0,
                           w.frame.cy - w.y0, &expected, &truth)) {
    r.ssim = train::Ssim(expected, truth);
    r.psnr_db = train::Psnr(expected, truth);
  }
  // Would ecml localize call this fix reliable? The same evidence and thresholds.
  if (a.temperature > 0) {
    bev::BevOptions b;  // the tile's BEV as a model of the default mount draws it (model::ModelSpec)
    b.size_px = protocol.tile_px;
    b.mpp = protocol.mpp;
    b.height_reference = bev::HeightReference::kGroundPlane;
    b.min_height_m = kDefaultMountHeightM;
    const search::Posterior post = search::ComputePosterior(a.result, protocol.mpp, a.temperature);
    const search::ReliabilityEvidence e = search::GatherReliabilityEvidence(
        post, a.confidence, bev::BevRenderer(b).Render(cloud, a.result.best.heading_rad), search::MapTexture(map_rgb),
        r.heading_deg, w.prior_deg, protocol.heading_noise_deg);
    const search::Reliability rel = search::AssessReliability(e, reliability);
    r.assessed = true;
    r.reliable = rel.reliable;
    r.reasons = rel.reasons;
    r.rival_ratio = e.rival_ratio, r.map_texture = e.map_texture, r.bev_pixels = e.bev_pixels;
  }
  if (!examples_dir.empty()) WriteExamples(examples_dir, method.name(), w, map_rgb, cloud, a, protocol);
  return r;
}

std::unique_ptr<Method> MakeMethod(const std::string& name, const EvalOptions& o, std::string* why_not) {
  if (name == "canny") return MakeCannyMethod(o.method);
  if (name == "random") return MakeRandomMethod();
  const auto it = o.models.find(name);
  if (it == o.models.end() || it->second.empty()) {
    *why_not = NoModelReason(name);
    return nullptr;
  }
  if (name == "default") {
    MethodOptions m = o.method;
    m.ensemble_with = o.default_ensemble_with;
    m.test_time_turns = o.default_test_time_turns;
    m.test_time_mirror = false;
    return MakeModelMethod(name, it->second, m);
  }
  return MakeModelMethod(name, it->second, o.method);
}

std::string ResultToJsonLine(const WaypointResult& r) {
  nlohmann::json j = {{"index", r.index},           {"scan", r.scan},
                      {"x_px", r.x_px},             {"y_px", r.y_px},
                      {"heading_deg", r.heading_deg}, {"truth_x_px", r.truth_x_px},
                      {"truth_y_px", r.truth_y_px}, {"truth_deg", r.truth_deg},
                      {"prior_deg", r.prior_deg},   {"error_px", r.error_px},
                      {"error_x_px", r.error_x_px}, {"error_y_px", r.error_y_px},
                      {"error_deg", r.error_deg},   {"random_error_px", r.random_error_px},
                      {"confidence", r.confidence}, {"seconds", r.seconds},
                      {"pairs", r.pairs},           {"ssim", r.ssim},
                      {"psnr_db", r.psnr_db},       {"skipped", r.skipped}};
  if (r.skipped) j["skip_reason"] = r.skip_reason;
  if (r.assessed)
    j["reliability"] = {{"reliable", r.reliable},       {"reasons", r.reasons},         {"rival_ratio", r.rival_ratio},
                        {"bev_pixels", r.bev_pixels}, {"map_texture", r.map_texture}};
  return j.dump();
}

WaypointResult ResultFromJsonLine(const std::string& line) {
  const nlohmann::json j = nlohmann::json::parse(line);
  WaypointResult r;
  r.index = j.at("index").get<int>();
  r.scan = j.at("scan").get<std::string>();
  for (auto [key, field] : std::initializer_list<std::pair<const char*, double*>>{
           {"x_px", &r.x_px}, {"y_px", &r.y_px}, {"heading_deg", &r.heading_deg}, {"truth_x_px", &r.truth_x_px},
           {"truth_y_px", &r.truth_y_px}, {"truth_deg", &r.truth_deg}, {"prior_deg", &r.prior_deg},
           {"error_px", &r.error_px}, {"error_x_px", &r.error_x_px}, {"error_y_px", &r.error_y_px},
           {"error_deg", &r.error_deg}, {"random_error_px", &r.random_error_px}, {"confidence", &r.confidence},
           {"seconds", &r.seconds}, {"ssim", &r.ssim}, {"psnr_db", &r.psnr_db}})
    *field = j.at(key).get<double>();
  r.pairs = j.at("pairs").get<long long>();
  r.skipped = j.at("skipped").get<bool>();
  if (r.skipped) r.skip_reason = j.value("skip_reason", "");
  if (j.contains("reliability")) {
    const auto& rel = j["reliability"];
    r.assessed = true;
    r.reliable = rel.at("reliable").get<bool>();
    r.reasons = rel.at("reasons").get<std::vector<std::string>>();
    r.rival_ratio = rel.at("rival_ratio").get<double>();
    r.bev_pixels = rel.at("bev_pixels").get<int>();
    r.map_texture = rel.at("map_texture").get<double>();
  }
  return r;
}

EvalResult RunEvaluation(const EvalOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  ValidateProtocol(o.protocol);
  if (o.report_dir.empty()) Fail("`report_dir` is required");
  if (o.methods.empty()) Fail("`methods`: no method given");
  std::set<std::string> seen;
  for (const auto& m : o.methods) {
    if (std::find(KnownMethods().begin(), KnownMethods().end(), m) == KnownMethods().end())
      Fail("`methods`: unknown method '", m, "' (known: ecml-ct, ecml-cnn, siamese, rsl, canny, classifier, random)");
    if (!seen.insert(m).second) Fail("`methods`: '", m, "' given twice");
  }
  for (const auto& s : o.sweeps)
    if (std::find(KnownSweeps().begin(), KnownSweeps().end(), s) == KnownSweeps().end())
      Fail("`sweeps`: unknown sweep '", s, "' (known: map-size, heading-noise, two-stage, cascade)");
  for (const auto& [name, file] : o.models)
    if (!seen.count(name)) Fail("`models` ", name, "=", file, ": '", name, "' is not among `methods`");
  model::SetComputeThreads(o.threads);

  const int margin = (o.protocol.map_px - o.protocol.tile_px) / 2;
  const train::TrainingData data = train::LoadTrainingData(ProtocolDataConfig(o.protocol, o.sources), margin);
  const std::vector<Waypoint> waypoints = PlanWaypoints(data, o.protocol);
  PrepareReportDir(o, ProtocolJson(o, waypoints));

  EvalResult result;
  result.protocol = o.protocol;
  result.waypoints = static_cast<int>(waypoints.size());
  for (const auto& s : o.sources) result.sources.push_back(s.drive + " @ " + s.map);
  for (const auto& name : o.methods) {
    MethodRow row;
    row.name = name;
    std::string why_not;
    std::unique_ptr<Method> method = MakeMethod(name, o, &why_not);
    if (!method) {
      row.description = why_not;
      log::Warn(name, ": skipped: ", why_not);
      result.rows.push_back(std::move(row));
      continue;
    }
    row.ran = true;
    row.description = method->description();
    const fs::path runs = fs::path(o.report_dir) / "runs" / (name + ".jsonl");
    std::map<int, WaypointResult> done = ReadDone(runs, waypoints);
    std::ofstream out(runs, std::ios::app);
    if (!out) Fail(runs.string(), ": cannot be written");
    ProgressBar bar(name, waypoints.size() - std::min(done.size(), waypoints.size()), "waypoints", o.progress);
    double sum_error = 0;
    int localized = 0;
    for (const auto& w : waypoints) {
      if (done.count(w.index)) continue;
      const std::string examples = w.index < o.examples ? (fs::path(o.report_dir) / "examples").string() : "";
      WaypointResult r = EvaluateWaypoint(*method, data, w, o.protocol, examples, o.reliability);
      if (r.skipped) log::Warn(name, ": ", r.scan, ": skipped: ", r.skip_reason);
      // The journal of waypoints done (`--resume` reads it back): appended line by line, so an
      // interrupted run keeps every waypoint whose line reached the disk.
      out << ResultToJsonLine(r) << "\n" << std::flush;
      if (!out) Fail(runs.string(), ": cannot be written (disk full?) after ", done.size(), " waypoints");
      if (!r.skipped) sum_error += r.error_px, ++localized;
      char status[96];
      std::snprintf(status, sizeof status, "mean error %.1f px", localized ? sum_error / localized : 0.0);
      bar.Advance(1, status);
      done[w.index] = std::move(r);
    }
    bar.Finish();
    for (auto& [index, r] : done) row.results.push_back(std::move(r));
    row.summary = Summarize(row.results);
    result.rows.push_back(std::move(row));
  }
  if (!o.sweeps.empty()) result.sweeps = RunSweeps(o, result);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WriteReport(o.report_dir, result, o);
  return result;
}

}  // namespace ecml::eval
