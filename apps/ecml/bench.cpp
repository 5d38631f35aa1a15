/// `ecml bench`: how fast ecml localizes on this machine. Times the CCT's scoring rate
/// (fp32 and the fast precision), whole queries with each search (`ecml localize`'s default: the
/// shipped dense pair pooled over its views; the cascade; the dense model alone; the paper's
/// two-stage; and optionally the exhaustive CCT), and the machine's
/// own bound (a GEMM in the fast precision timed in the same run). Makes its own models and scene when none are
/// given, so it runs on a fresh clone; then the models are untrained and only the timings mean
/// anything (agreement of untrained models is reported but says little).
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "bench_track.h"
#include "command.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/core/cpu.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/compute.h"
#include "ecml/model/model_file.h"
#include "ecml/localize/ensemble.h"
#include "ecml/localize/localize.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct BenchArgs {
  std::string model, proposal_model, map, scan;
  std::vector<std::string> ensemble_with;  // dense models pooled with --proposal-model ("ensemble")
  int test_time_turns = 0;                 // ... each seen at this many quarter turns (0: localize's default)
  bool test_time_mirror = false;           // ... and mirrored
  std::optional<double> heading_deg;
  int queries = 3, exhaustive_queries = 0, map_px = 192, threads = 0, rate_side = 32;
  double heading_tolerance_deg = 10.0;
  double template_turn_deg = localize::kDefaultTemplateTurnDeg;  // as ecml localize --template-turn-deg, for every dense model
  std::uint64_t seed = 1;
  bool json = false, no_progress = false;
  std::vector<std::string> searches{"default", "cascade", "dense", "two-stage"};
  search::CascadeOptions cascade;
};

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

/// TFLOP/s of a 2048 x 2048 bf16 matrix product on the model's threads.
/// TFLOP/s of a 2048^2 GEMM in `dtype` (the fast precision's: bf16 where native, else fp32).
double GemmTflops(torch::ScalarType dtype) {
  const int64_t n = 2048;
  auto a = torch::randn({n, n}).to(dtype), b = torch::randn({n, n}).to(dtype);
  auto c = torch::mm(a, b);  // warm-up
  const int reps = 6;
  const auto start = Clock::now();
  for (int i = 0; i < reps; ++i) c = torch::mm(a, b);
  return 2.0 * n * n * n * reps / Seconds(start) / 1e12;
}

/// Pairs per second of `net` scoring a window of side x side tiles (one BEV), median of 3 runs.
double PairsPerSecond(model::EnergyNet& net, model::Precision precision, int side) {
  torch::NoGradGuard no_grad;
  const int d = net.tile_px();
  net.set_precision(precision);
  auto lidar = torch::rand({net.lidar_channels(), d, d});
  auto window = torch::rand({3, d + side - 1, d + side - 1});
  auto top_left = torch::empty({side * side, 2}, torch::kInt64);
  for (int i = 0; i < side * side; ++i) top_left[i][0] = i % side, top_left[i][1] = i / side;
  net.ScoreWindow(lidar, window, top_left.narrow(0, 0, std::min(64, side * side)), 256);  // warm-up
  std::vector<double> rates;
  for (int r = 0; r < 3; ++r) {
    const auto start = Clock::now();
    net.ScoreWindow(lidar, window, top_left, 256);
    rates.push_back(side * side / Seconds(start));
  }
  return Median(rates);
}

/// One query: a map, a scan and the truth on that map (when known), the heading prior.
struct Query {
  geo::SatelliteMap map;
  PointCloud cloud;
  double prior_deg = 0;
  std::optional<PixelXY> truth;
};

/// The scene of the queries: a procedural town with a simulated drive (one frame per query,
/// each on its own map_px map around the frame at a random offset), or the given map and scan.
std::vector<Query> MakeQueries(const BenchArgs& a, double mpp, int tile_px, const fs::path& tmp) {
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> noise(-a.heading_tolerance_deg, a.heading_tolerance_deg);
  std::vector<Query> queries;
  if (!a.map.empty()) {
    geo::MapLoadOptions o;
    o.mpp = mpp;
    const geo::SatelliteMap map = geo::SatelliteMap::Load(a.map, o);
    const PointCloud cloud = io::ReadPointCloud(a.scan);
    for (int q = 0; q < a.queries; ++q) queries.push_back({map, cloud, *a.heading_deg, std::nullopt});
    return queries;
  }
  sim::ProceduralOptions world_options;
  world_options.kind = sim::WorldKind::kTown;
  world_options.seed = a.seed;
  world_options.size_m = (a.map_px + 2 * tile_px) * mpp * 1.6;
  const sim::World world = sim::GenerateProceduralWorld(world_options);
  sim::WriteWorldRasters(world, tmp.string(), "map.tif");
  sim::SimulationOptions sim_options;
  sim_options.frames = a.queries;
  sim_options.seed = a.seed;
  sim_options.route.spacing_m = 40;
  sim_options.route.min_leg_m = 100;
  sim_options.progress = false;
  sim::Simulator(sim_options).Run(world, tmp.string());
  geo::MapLoadOptions o;
  o.mpp = mpp;
  o.progress = false;
  const geo::SatelliteMap full = geo::SatelliteMap::Load((tmp / "map.tif").string(), o);
  const io::KittiDrive drive = io::ReadKittiDrive((tmp / "drive_0000").string());
  const int m = std::min({a.map_px, full.width(), full.height()});
  for (const io::KittiFrame& f : drive.frames) {
    const PixelXY p = full.LatLonToPixel({f.oxts.lat, f.oxts.lon});
    const int px = static_cast<int>(std::lround(p.x)), py = static_cast<int>(std::lround(p.y));
    std::uniform_int_distribution<int> offset(tile_px / 2, m - tile_px / 2);
    const int x0 = std::clamp(px - offset(rng), 0, full.width() - m), y0 = std::clamp(py - offset(rng), 0, full.height() - m);
    Query q{geo::SatelliteMap::FromImage(full.Crop(x0 + m / 2, y0 + m / 2, m), mpp, geo::GeoTransform{}, ""),
            io::ReadPointCloud(f.scan_path), RadToDeg(f.oxts.yaw) + noise(rng), PixelXY{p.x - x0, p.y - y0}};
    queries.push_back(std::move(q));
  }
  return queries;
}

std::shared_ptr<model::EnergyNet> LoadOrCreate(const std::string& path, const std::string& arch) {
  if (!path.empty()) {
    auto net = model::LoadModelFile(path, torch::kCPU);
    net->train(false);
    return net;
  }
  model::ModelSpec spec;
  spec.arch = arch;
  torch::manual_seed(1);
  auto net = model::CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  return net;
}

bool Agree(const search::SearchResult& a, const search::SearchResult& b) {
  return std::abs(a.best.x_px - b.best.x_px) <= 1 && std::abs(a.best.y_px - b.best.y_px) <= 1 &&
         std::abs(WrapDeg(RadToDeg(a.best.heading_rad - b.best.heading_rad))) <= 1.0 + 1e-9;
}

void Run(const BenchArgs& a) {
  if (a.map.empty() != a.scan.empty()) Fail("--map and --scan go together");
  if (!a.map.empty() && !a.heading_deg) Fail("--heading is required with --map and --scan");
  if (a.queries < 1) Fail("--queries must be >= 1, got ", a.queries);
  if (a.exhaustive_queries < 0 || a.exhaustive_queries > a.queries)
    Fail("--exhaustive-queries must be within 0..--queries, got ", a.exhaustive_queries);
  if (a.map_px < 64) Fail("--map-px must be >= 64, got ", a.map_px);
  search::ValidateCascadeOptions(a.cascade);
  const auto wants = [&a](const std::string& s) { return std::find(a.searches.begin(), a.searches.end(), s) != a.searches.end(); };
  for (const std::string& s : a.searches)
    if (s != "default" && s != "cascade" && s != "dense" && s != "two-stage")
      Fail("--searches: unknown search '", s, "' (default, cascade, dense, two-stage)");
  const int threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  model::SetComputeThreads(threads);
  const std::string cpu = ThisCpu().name;
  const bool has_bf16 = ThisCpu().bf16;
  const bool progress = !a.no_progress;

  auto scorer = LoadOrCreate(a.model, "ecml-ct");
  auto proposal = LoadOrCreate(a.proposal_model, "siamese");
  if (scorer->dense()) Fail("--model ", a.model, ": a dense model; the bench's --model is the CCT scorer");
  if (!proposal->dense()) Fail("--proposal-model ", a.proposal_model, ": not a dense model (ecml train --model siamese)");
  const bev::BevRenderer scorer_renderer(model::BevOptionsFor(scorer->spec()));
  const bev::BevRenderer proposal_renderer(model::BevOptionsFor(proposal->spec()));
  // ecml localize's default search ("default"), as localize builds it: the proposal model pooled
  // with the shipped partner (or --ensemble-with), each at the default's views (or
  // --test-time-turns), over every pose, in the fast precision. With --ensemble-with or
  // --test-time-turns it is reported as "ensemble" too.
  const localize::Pool pool = localize::ResolvePool(a.ensemble_with.empty(), a.ensemble_with, a.test_time_turns,
                                                   /*dense=*/true, "--ensemble-with");
  const std::vector<std::string>& ensemble_files = pool.files;
  const int turns = pool.test_time_turns;
  const bool custom_pool = !a.ensemble_with.empty() || a.test_time_turns > 0 || a.test_time_mirror;
  // A copy of the proposal model of its own: the pool runs in the fast precision, "dense" and
  // the cascade's proposals in the proposal model's.
  std::vector<std::shared_ptr<model::EnergyNet>> member_nets{LoadOrCreate(a.proposal_model, "siamese")};
  localize::Ensemble models;
  models.Add(*member_nets[0], a.proposal_model);
  for (const std::string& file : ensemble_files) {
    auto net = model::LoadModelFile(file, torch::kCPU);
    net->train(false);
    if (!net->dense()) Fail("--ensemble-with ", file, ": not a dense model (ecml train --model siamese)");
    models.Add(*net, file);
    member_nets.push_back(std::move(net));
  }
  const std::vector<localize::EnsembleMember> members = models.Views(turns, a.test_time_mirror);

  json j;
  j["cpu"] = cpu;
  j["cpu_detail"] = ThisCpu().Describe();  // ISA and family/model: "AMD EPYC" alone names several CPUs
  j["threads"] = threads;
  // The bound is the fast precision's GEMM rate: where bf16 is emulated (no AMX, no
  // AVX512-BF16) LibTorch's bf16 GEMM ran at 2 GFLOP/s (AMD EPYC, avx2, family 23), which bounds
  // nothing ecml runs there; it then times the fp32 GEMM, and bf16_gemm_tflops is null.
  const double tflops = GemmTflops(has_bf16 ? torch::kBFloat16 : torch::kFloat32);
  j["bf16_gemm_tflops"] = has_bf16 ? json(tflops) : json(nullptr);
  j["gemm"] = {{"dtype", has_bf16 ? "bf16" : "fp32"}, {"tflops", tflops}};
  j["bound_pairs_per_s"] = tflops * 1e12 / 0.34e9;
  const model::Precision fast = has_bf16 ? model::Precision::kBFloat16 : model::Precision::kFloat32;
  j["fast_precision"] = has_bf16 ? "bf16" : "fp32";
  j["pairs_per_s"] = {{"fp32", PairsPerSecond(*scorer, model::Precision::kFloat32, a.rate_side)},
                      {"fast", PairsPerSecond(*scorer, fast, a.rate_side)}};
  scorer->set_precision(fast);
  for (auto& net : member_nets) net->set_precision(fast);  // as ecml localize's auto precision
  proposal->set_template_turn_deg(a.template_turn_deg);
  for (auto& net : member_nets) net->set_template_turn_deg(a.template_turn_deg);
  j["template_turn_deg"] = a.template_turn_deg;

  const fs::path tmp = fs::temp_directory_path() / ("ecml-bench-" + std::to_string(::getpid()));
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{tmp};
  fs::create_directories(tmp);
  const std::vector<Query> queries = MakeQueries(a, scorer->spec().mpp, scorer->tile_px(), tmp);

  std::vector<double> t_default, t_cascade, t_two_stage, t_dense, t_exhaustive, refine_pairs;
  int agree = 0;
  std::vector<double> default_error, cascade_error, dense_error;
  ProgressBar bar("bench queries", queries.size(), "queries", progress);
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const Query& q = queries[i];
    search::SearchOptions options;
    options.headings = search::HeadingRange{q.prior_deg, a.heading_tolerance_deg};
    search::CascadeOptions c = a.cascade;
    c.proposal_temperature = proposal->spec().temperature;
    const auto error_px = [&q](const search::SearchResult& r) {
      return std::hypot(r.best.x_px - q.truth->x, r.best.y_px - q.truth->y);
    };
    search::SearchResult pooled;
    if (wants("default") || static_cast<int>(i) < a.exhaustive_queries) {
      options.method = search::SearchMethod::kExhaustive;
      pooled = localize::LocalizeEnsemble(members, q.cloud, q.map, options);
      t_default.push_back(pooled.seconds);
      if (q.truth) default_error.push_back(error_px(pooled));
    }
    if (wants("cascade")) {
      const search::CascadeResult cascade =
          localize::LocalizeCascade(*proposal, proposal_renderer, *scorer, scorer_renderer, q.cloud, q.map, options, c);
      t_cascade.push_back(cascade.result.seconds);
      refine_pairs.push_back(static_cast<double>(cascade.stages.back().pairs));
      if (q.truth) cascade_error.push_back(error_px(cascade.result));
    }
    if (wants("dense")) {
      options.method = search::SearchMethod::kExhaustive;
      const search::SearchResult dense = localize::Localize(*proposal, proposal_renderer, q.cloud, q.map, options);
      t_dense.push_back(dense.seconds);
      if (q.truth) dense_error.push_back(error_px(dense));
    }
    if (wants("two-stage")) {
      options.method = search::SearchMethod::kTwoStage;  // the paper's m = 3, n = 2 deg, k = 10
      t_two_stage.push_back(localize::Localize(*scorer, scorer_renderer, q.cloud, q.map, options).seconds);
    }
    if (static_cast<int>(i) < a.exhaustive_queries) {
      options.method = search::SearchMethod::kExhaustive;
      const search::SearchResult ex = localize::Localize(*scorer, scorer_renderer, q.cloud, q.map, options);
      t_exhaustive.push_back(ex.seconds);
      agree += Agree(pooled, ex);
    }
    bar.Advance(1);
  }
  bar.Finish();
  const search::PoseGrid grid(queries[0].map.width(), queries[0].map.height(), scorer->tile_px(),
                              search::HeadingRange{0.0, a.heading_tolerance_deg});
  const double fast_rate = j["pairs_per_s"]["fast"].get<double>();
  const auto median_or_null = [](const std::vector<double>& v) { return v.empty() ? json(nullptr) : json(Median(v)); };
  j["query_s"] = {{"default", median_or_null(t_default)}, {"cascade", median_or_null(t_cascade)},
                  {"two_stage", median_or_null(t_two_stage)}, {"dense", median_or_null(t_dense)},
                  {"ensemble", custom_pool ? median_or_null(t_default) : json(nullptr)}};
  if (t_exhaustive.empty()) {
    // Not run (it takes grid size / rate): the estimate from the measured rate, marked as such.
    j["query_s"]["exhaustive"] = static_cast<double>(grid.size()) / fast_rate;
    j["exhaustive_estimated"] = true;
    j["agreement_with_exhaustive"] = nullptr;
  } else {
    j["query_s"]["exhaustive"] = Median(t_exhaustive);
    j["exhaustive_estimated"] = false;
    j["agreement_with_exhaustive"] = static_cast<double>(agree) / static_cast<double>(t_exhaustive.size());
  }
  j["speedup_default_vs_two_stage"] =
      t_two_stage.empty() || t_default.empty() ? json(nullptr) : json(Median(t_two_stage) / Median(t_default));
  j["speedup_default_vs_exhaustive"] =
      t_default.empty() ? json(nullptr) : json(j["query_s"]["exhaustive"].get<double>() / Median(t_default));
  j["default_refine_pairs"] = t_default.empty() ? json(nullptr) : json(0);  // the default scores no CCT pair
  j["cascade_refine_pairs"] = median_or_null(refine_pairs);
  j["cascade"] = {{"proposals", a.cascade.proposals}, {"radius_px", a.cascade.radius_px},
                  {"radius_deg", a.cascade.radius_deg}, {"nms_px", a.cascade.nms_px}};
  j["queries"] = queries.size();
  j["map_px"] = {queries[0].map.width(), queries[0].map.height()};
  j["headings"] = grid.num_headings();
  j["grid_poses"] = grid.size();
  j["models"] = {{"scorer", a.model.empty() ? "untrained ecml-ct" : a.model},
                 {"proposal", a.proposal_model.empty() ? "untrained siamese" : a.proposal_model},
                 {"ensemble_with", ensemble_files},
                 {"test_time_turns", turns},
                 {"test_time_mirror", a.test_time_mirror}};
  j["median_error_px"] = {{"default", median_or_null(default_error)}, {"cascade", median_or_null(cascade_error)},
                          {"dense", median_or_null(dense_error)},
                          {"ensemble", custom_pool ? median_or_null(default_error) : json(nullptr)}};
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  j["peak_rss_mb"] = static_cast<double>(usage.ru_maxrss) / 1024.0;

  if (a.json) {
    std::printf("%s\n", j.dump().c_str());
    return;
  }
  std::printf("%s\n", j.dump(2).c_str());
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* cmd = root.add_subcommand(
      "bench", "Time localization on this machine: CCT pairs/s (fp32, bf16), query seconds of each search, the GEMM "
               "bound (bf16 where native, else fp32); makes its own untrained models and scene unless given");
  cmd->add_flag("--json", a->json, "print one JSON line");
  cmd->add_option("--model", a->model, "the CCT scorer (.ecml); default: an untrained ECML-CT");
  cmd->add_option("--proposal-model", a->proposal_model, "the dense proposal model (.ecml); default: an untrained siamese");
  cmd->add_option("--ensemble-with", a->ensemble_with,
                  "the default search pools --proposal-model with these dense models (files or folders, e.g. "
                  "models/siamese-ensemble; also reported as \"ensemble\") instead of the shipped partner "
                  "(models/" + std::string(localize::kDefaultPartner) + ")")
      ->check(CLI::ExistingPath);
  cmd->add_option("--test-time-turns", a->test_time_turns,
                  "views per model of the default search: 1, 2 or 4 quarter turns (0: ecml localize's default, " +
                      std::to_string(localize::kDefaultPairTestTimeTurns) + " with the shipped partner, " +
                      std::to_string(localize::kDenseTestTimeTurns) + " for a dense model alone)")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1, 2, 4}));
  cmd->add_flag("--test-time-mirror", a->test_time_mirror, "... and mirrored (twice the views)");
  cmd->add_option("--map", a->map, "satellite map of the queries (with --scan and --heading); default: a procedural town");
  cmd->add_option("--scan", a->scan, "lidar scan of the queries");
  cmd->add_option("--heading", a->heading_deg, "heading prior of --scan, degrees counter-clockwise from east");
  cmd->add_option("--queries", a->queries, "queries timed (medians reported)")->capture_default_str();
  cmd->add_option("--exhaustive-queries", a->exhaustive_queries,
                  "of them, run the exhaustive CCT on this many (slow: grid size / pairs per s each); 0: estimate it")
      ->capture_default_str();
  cmd->add_option("--searches", a->searches,
                  "searches timed: default (ecml localize's: the dense pair pooled over its views), cascade (dense "
                  "proposals refined by the CCT), dense (the proposal model alone, one view), two-stage (the paper's)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--map-px", a->map_px, "side of each procedural query map, pixels")->capture_default_str();
  cmd->add_option("--heading-tolerance", a->heading_tolerance_deg, "prior +- this many degrees at 1 degree")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "CPU threads (0: all cores)")->capture_default_str();
  cmd->add_option("--rate-tiles", a->rate_side, "pairs/s: a window of this many x this many tiles, 3 times")
      ->capture_default_str()
      ->check(CLI::Range(1, 128));
  cmd->add_option("--template-turn-deg", a->template_turn_deg,
                  "dense models: as ecml localize --template-turn-deg (0: every heading's BEV through the lidar tower)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, kMaxTemplateTurnDeg));
  cmd->add_option("--seed", a->seed, "seed of the procedural scene and the priors")->capture_default_str();
  cmd->add_option("--proposals", a->cascade.proposals, "cascade: N proposals")->capture_default_str();
  cmd->add_option("--proposal-radius-px", a->cascade.radius_px, "cascade: refinement radius, pixels")->capture_default_str();
  cmd->add_option("--proposal-radius-deg", a->cascade.radius_deg, "cascade: refinement radius, degrees")->capture_default_str();
  cmd->add_option("--proposal-nms-px", a->cascade.nms_px, "cascade: suppression radius, pixels")->capture_default_str();
  cmd->add_flag("--no-progress", a->no_progress, "no progress bar");
  // The tracker (ecml track): cold start per map size, then the converged seconds per frame.
  auto t = std::make_shared<TrackBenchArgs>();
  cmd->add_flag("--track", t->enabled,
                "time ecml track instead (the shipped models): the cold start and the converged seconds per frame on a "
                "procedural suburb of each --track-map-px side, simulated with one drive, and on --drive with --map "
                "when given");
  cmd->add_option("--drive", t->drive, "--track: also a KITTI raw drive on --map")->check(CLI::ExistingDirectory);
  cmd->add_option("--track-map-px", t->map_px, "--track: sides of the simulated maps")->delimiter(',')->capture_default_str();
  cmd->add_option("--track-frames", t->frames, "--track: frames tracked per map")->capture_default_str();
  cmd->add_flag("--track-heading-unknown", t->heading_unknown, "--track: also the cold start without a heading");
  cmd->callback([a, t] {
    if (!t->enabled) return Run(*a);
    t->map = a->map;
    t->seed = a->seed;
    t->threads = a->threads;
    t->test_time_turns = a->test_time_turns;
    t->json = a->json;
    t->progress = !a->no_progress;
    RunTrackBench(*t);
  });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
