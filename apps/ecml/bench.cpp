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
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench_queries.h"
#include "bench_track.h"
#include "command.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/model/compute.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

void CheckArgs(const BenchArgs& a) {
  if (a.map.empty() != a.scan.empty()) Fail("--map and --scan go together");
  if (!a.map.empty() && !a.heading_deg) Fail("--heading is required with --map and --scan");
  if (a.queries < 1) Fail("--queries must be >= 1, got ", a.queries);
  if (a.exhaustive_queries < 0 || a.exhaustive_queries > a.queries)
    Fail("--exhaustive-queries must be within 0..--queries, got ", a.exhaustive_queries);
  if (a.map_px < 64) Fail("--map-px must be >= 64, got ", a.map_px);
  search::ValidateCascadeOptions(a.cascade);
}

void Run(const BenchArgs& a) {
  CheckArgs(a);
  const int threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  model::SetComputeThreads(threads);
  BenchModels models(a);
  json j = MachineRates(models, a, threads);
  const fs::path tmp = fs::temp_directory_path() / ("ecml-bench-" + std::to_string(::getpid()));
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{tmp};
  fs::create_directories(tmp);
  const std::vector<Query> queries = MakeQueries(a, models.scorer->spec().mpp, models.scorer->tile_px(), tmp);
  AddQueryFigures(a, models, queries, TimeQueries(a, models, queries), j);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  j["peak_rss_mb"] = static_cast<double>(usage.ru_maxrss) / 1024.0;
  std::printf("%s\n", a.json ? j.dump().c_str() : j.dump(2).c_str());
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
  cmd->add_option_function<std::vector<std::string>>(
         "--searches",
         [a](const std::vector<std::string>& names) {
           a->searches.clear();
           for (const std::string& n : names) a->searches.push_back(ParseName<BenchSearch>(n, "--searches"));
         },
         "searches timed: default (ecml localize's: the dense pair pooled over its views), cascade (dense "
         "proposals refined by the CCT), dense (the proposal model alone, one view), two-stage (the paper's)")
      ->delimiter(',')
      ->check(EnumNameCheck<BenchSearch>())
      ->type_name("default|cascade|dense|two-stage")
      ->default_str("default,cascade,dense,two-stage");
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
