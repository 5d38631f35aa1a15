/// `ecml eval`: the paper's experiment (Table I and its figures) with every method of its
/// comparison on the same waypoints, maps and priors, written as a report (eval/evaluation.h).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <sstream>

#include "cascade_flags.h"
#include "command.h"
#include "protocol_flags.h"
#include "ecml/localize/shipped_models.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/eval/evaluation.h"
#include "ecml/eval/report.h"
#include "ecml/protocol/cross_validation.h"

namespace ecml::app {
namespace {

struct EvalArgs {
  std::vector<std::string> drives, data_dirs, routes, models, sweeps, fold_models;
  ProtocolArgs protocol;
  std::string folds;
  bool waypoints_given = false;
  std::string map, methods = "default,ecml-ct,ecml-cnn,siamese,rsl,canny,classifier,random";
  eval::EvalOptions options;
  bool no_progress = false;
  int proposal_turns = 0;  // --proposal-test-time-turns; 0: the default
  int tracked_drives = 0;  // --tracked-drives
};

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// --protocol: every fold of the protocol (or --folds) through the same options.
void RunProtocol(EvalArgs& a) {
  if (!a.drives.empty() || !a.data_dirs.empty() || !a.routes.empty())
    Fail("--protocol brings its own places: give no --drive, --data or --route with it");
  protocol::ProtocolSpec spec = LoadProtocolArgs(a.protocol);
  if (a.waypoints_given) spec.evaluation.waypoints = a.options.protocol.waypoints;
  protocol::ProtocolRunOptions p;
  p.eval = a.options;
  p.report_dir = a.options.report_dir;
  p.folds = SplitCommas(a.folds);
  p.tracked_drives = a.tracked_drives;
  for (const auto& m : a.fold_models) {
    const auto colon = m.find(':'), eq = m.find('=');
    if (colon == std::string::npos || eq == std::string::npos || colon == 0 || eq < colon + 2 || eq + 1 == m.size())
      Fail("--fold-model ", m, ": expected FOLD:METHOD=FILE (e.g. --fold-model fields:siamese=out/fields/model.ecml)");
    p.fold_models[m.substr(0, colon)][m.substr(colon + 1, eq - colon - 1)] = m.substr(eq + 1);
  }
  const protocol::ProtocolResult r = protocol::RunProtocol(spec, p);
  std::printf("%s", protocol::ProtocolTableMarkdown(spec, r).c_str());
  std::printf("\nreport: %s/report.html (%.1f s)\n", p.report_dir.c_str(), r.seconds);
}

void Run(EvalArgs& a) {
  eval::EvalOptions& o = a.options;
  if (a.protocol.file.empty()) {
    o.sources = train::ResolveSources(a.drives, a.map, a.data_dirs, a.routes);
    if (o.sources.empty())
      Fail("no test data: give --drive DRIVE --map MAP, --drive DRIVE@MAP, --data SIMOUT, --route DIR or --protocol FILE");
  }
  o.methods = SplitCommas(a.methods);
  o.progress = !a.no_progress;
  for (const auto& m : a.models) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      Fail("--model ", m, ": expected NAME=FILE (e.g. --model ecml-ct=models/ecml-ct.ecml)");
    o.models[m.substr(0, eq)] = m.substr(eq + 1);
  }
  // Learned methods without --model use the shipped model where there is one; `default` is
  // `ecml localize` with its defaults: the shipped dense model pooled with its partner.
  for (const auto& m : o.methods)
    if (eval::IsLearned(m) && !o.models.count(m))
      if (auto shipped = localize::FindShippedModel(m == "default" ? localize::kDefaultModel : m + ".ecml"))
        o.models[m] = *shipped;
  const localize::DefaultPartners partners = localize::FindDefaultPartners();
  o.default_ensemble_with = partners.files;
  o.default_test_time_turns = partners.test_time_turns;
  for (const auto& s : a.sweeps)
    for (const auto& name : SplitCommas(s)) o.sweeps.push_back(name);
  const bool cascade_swept = std::find(o.sweeps.begin(), o.sweeps.end(), "cascade") != o.sweeps.end();
  // The cascade's default proposals are `ecml localize`'s: the shipped pair at its views.
  if ((o.method.search == "cascade" || cascade_swept) && o.method.proposal_model.empty()) {
    o.method.proposal_model =
        localize::ShippedModelPath(localize::kDefaultModel, "--search cascade needs --proposal-model");
    if (o.method.proposal_ensemble_with.empty()) {
      o.method.proposal_ensemble_with = partners.files;
      if (a.proposal_turns == 0) o.method.proposal_test_time_turns = partners.test_time_turns;
    }
  }
  if (a.proposal_turns > 0) o.method.proposal_test_time_turns = a.proposal_turns;
  o.method.proposal_ensemble_with = localize::ModelFilesIn(o.method.proposal_ensemble_with, "--proposal-ensemble-with");
  if (!a.protocol.file.empty()) return RunProtocol(a);
  const eval::EvalResult r = eval::RunEvaluation(o);
  std::printf("%s", eval::TableMarkdown(r).c_str());
  std::printf("\nreport: %s/report.html (%.1f s)\n", o.report_dir.c_str(), r.seconds);
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* cmd = root.add_subcommand(
      "eval",
      "Evaluate localization methods under the paper's protocol (Sec. IV, Table I): waypoints spread over the "
      "test drives, a 192-px map around each with the vehicle at a random offset, a compass prior off by up to "
      "±10 deg; every method on the same maps and priors. Writes DIR/table.md, table.csv, speed.md, figures/, "
      "examples/, runs/METHOD.jsonl (per waypoint) and report.html. Learned methods without --model use the "
      "shipped models/METHOD.ecml; `default` is `ecml localize` with its defaults (models/siamese.ecml pooled "
      "with models/siamese-context96-v2.ecml, two views each); a method with no model is listed as skipped, "
      "with the reason.");
  eval::EvalOptions& o = a->options;
  cmd->add_option("--drive", a->drives, "KITTI raw drive folder, or DRIVE@MAP (repeatable)");
  cmd->add_option("--map", a->map, "georeferenced satellite map for --drive values without @MAP");
  cmd->add_option("--data", a->data_dirs, "`ecml simulate` output folder: its drive_* on its map.tif (repeatable)");
  cmd->add_option("--route", a->routes,
                  "a route in the ECML authors' layout (lidar_data/*.npy, *_odom_synced.txt, sat_images/): real lidar "
                  "on the map it carries (repeatable)");
  AddProtocolFlags(cmd, &a->protocol,
                   "an evaluation protocol (configs/protocols/*.yaml): its places are prepared, every fold evaluated "
                   "into --report/FOLD/, and --report/table.md, table.csv, report.html hold a row per fold and the "
                   "worst fold; --waypoints, when given, overrides the protocol's");
  cmd->add_option("--folds", a->folds, "--protocol: comma-separated folds to run (default: all)");
  cmd->add_option("--fold-model", a->fold_models,
                  "--protocol: FOLD:METHOD=FILE, a model trained without that fold's test place (repeatable; a fold's "
                  "own default model is the whole default, no partners)");
  cmd->add_option("--tracked-drives", a->tracked_drives,
                  "--protocol: also track the first N drives of each fold's test place with ecml track (the fold's "
                  "default model), one-shot against tracked on the same frames: table.md's \"Tracked along drives\"")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--report", o.report_dir, "report folder (created)")->required();
  cmd->add_option("--methods", a->methods, "comma-separated methods, in table order")->capture_default_str();
  cmd->add_option("--model", a->models, "NAME=FILE: the model file of a learned method (repeatable)");
  cmd->add_option("--waypoints", o.protocol.waypoints, "waypoints, spread evenly over all frames")->capture_default_str();
  cmd->add_option("--seed", o.protocol.seed, "seeds the map crops, the compass priors and `random`")->capture_default_str();
  cmd->add_option("--map-px", o.protocol.map_px, "side of each search map, pixels (paper 192 = 351 m)")->capture_default_str();
  cmd->add_option("--heading-noise-deg", o.protocol.heading_noise_deg,
                  "compass prior error, uniform in ±this; searched ±this at 1 deg")->capture_default_str();
  cmd->add_option("--tile-px", o.protocol.tile_px, "tile and BEV side, pixels (models must match)")->capture_default_str();
  cmd->add_option("--search", o.method.search,
                  "search of the learned methods: default (dense models exhaustive, others two-stage as the paper), "
                  "exhaustive, two-stage, cascade (a dense --proposal-model proposes, the method refines)")
      ->check(CLI::IsMember({"default", "exhaustive", "two-stage", "cascade"}))->capture_default_str();
  cmd->add_option("--stride-px", o.method.stride_px, "two-stage: coarse stride m, pixels")->capture_default_str();
  cmd->add_option("--stride-deg", o.method.stride_deg, "two-stage: coarse stride n, degrees")->capture_default_str();
  cmd->add_option("--top-k", o.method.top_k, "two-stage: coarse poses refined")->capture_default_str();
  cmd->add_option("--proposal-model", o.method.proposal_model,
                  "--search cascade: the dense model that proposes (default: the shipped models/siamese.ecml, pooled with "
                  "its partner as ecml localize pools them)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--proposal-ensemble-with", o.method.proposal_ensemble_with,
                  "--search cascade: dense model files (or folders of them) pooled with --proposal-model's proposals "
                  "(default with no --proposal-model: the shipped models/siamese-context96-v2.ecml)");
  cmd->add_option("--proposal-test-time-turns", a->proposal_turns,
                  "--search cascade: views of each proposal model, 1, 2 or 4 (default: 2 for the shipped pair, else 1)")
      ->check(CLI::IsMember({1, 2, 4}));
  cmd->add_option("--proposal-pool-weight", o.method.cascade.proposal_weight,
                  "--search cascade: refined energies = the method's over its temperature + this weight times the "
                  "pooled proposal energy (0: the method's alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddCascadePoseFlag(cmd, &o.method.cascade.pose, "--search cascade: ");
  cmd->add_option("--proposals", o.method.cascade.proposals, "--search cascade: distinct proposals refined")->capture_default_str();
  cmd->add_option("--batch", o.method.batch, "poses per model batch")->capture_default_str();
  cmd->add_option("--test-time-turns", o.method.test_time_turns,
                  "learned methods outside the cascade: also score the map and scan turned by quarter turns and pool "
                  "the views (1, 2 or 4; ecml localize's default for a dense model is 4)")
      ->check(CLI::IsMember({1, 2, 4}))
      ->capture_default_str();
  cmd->add_flag("--test-time-mirror", o.method.test_time_mirror, "... and the mirrored views (twice the cost)");
  cmd->add_option("--bf16", o.method.bf16, "bf16 inference of the learned methods (true/false)")->capture_default_str();
  o.method.template_turn_deg = localize::kDefaultTemplateTurnDeg;
  cmd->add_option("--template-turn-deg", o.method.template_turn_deg,
                  "dense models: as ecml localize --template-turn-deg (0: every heading's BEV through the lidar tower)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, kMaxTemplateTurnDeg));
  cmd->add_option("--mount-height-m", o.method.mount_height_m,
                  "learned methods: as ecml localize --mount-height-m (default: each model file's own)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_flag("--map-standardize", o.method.map_standardize,
                "dense models: as ecml localize --map-standardize (each search map's own colour statistics)");
  cmd->add_option("--threads", o.threads, "CPU threads")->capture_default_str();
  cmd->add_option("--examples", o.examples, "the first N waypoints are drawn per method (Fig. 4)")->capture_default_str();
  cmd->add_option("--sweep", a->sweeps,
                  "also re-run the first --sweep-waypoints with one setting varied (comma-separated or repeated): "
                  "map-size (96..384 px), heading-noise (0..30 deg), two-stage (m 1..8, n 1..4: Fig. 3), "
                  "cascade (N 1..24); figures and sweeps/*.csv in the report");
  cmd->add_option("--sweep-method", o.sweep_method, "the method swept (default: the first learned method that ran)");
  cmd->add_option("--sweep-waypoints", o.sweep_waypoints, "waypoints per sweep setting")->capture_default_str();
  cmd->add_flag("--sweep-two-stage-live", o.sweep_two_stage_live,
                "two-stage sweep: run each of its 32 settings (default: score every pose of a waypoint once, "
                "exhaustively, and replay each setting from those energies, its time = its pairs x the exhaustive "
                "search's seconds per pair)");
  cmd->add_flag("--resume", o.resume, "continue an interrupted run in the same --report folder (same protocol)");
  cmd->add_flag("--no-progress", a->no_progress, "no progress bar");
  // The fields that library messages name, as this command's flags.
  NameFields(cmd, {
           {"drive", "--drive"}, {"map", "--map"}, {"data", "--data"}, {"waypoints", "--waypoints"},
           {"map_px", "--map-px"}, {"heading_noise_deg", "--heading-noise-deg"}, {"search", "--search"},
           {"proposal_model", "--proposal-model"}, {"proposal_ensemble_with", "--proposal-ensemble-with"},
           {"resume", "--resume"}, {"report_dir", "--report"},
           {"methods", "--methods"}, {"sweeps", "--sweep"}, {"models", "--model"}});
  Group(cmd, "Protocol", {"--protocol", "--protocol-data", "--shared", "--folds", "--fold-model", "--tracked-drives"});
  Group(cmd, "The paper's waypoints", {"--waypoints", "--seed", "--map-px", "--heading-noise-deg", "--tile-px"});
  Group(cmd, "Search", {"--search", "--stride-px", "--stride-deg", "--top-k", "--batch", "--test-time-turns",
                        "--test-time-mirror", "--bf16", "--template-turn-deg", "--mount-height-m", "--map-standardize",
                        "--threads"});
  Group(cmd, "Cascade", {"--proposal-model", "--proposal-ensemble-with", "--proposal-test-time-turns",
                         "--proposal-pool-weight", "--proposals"});
  Group(cmd, "Sweeps", {"--sweep", "--sweep-method", "--sweep-waypoints", "--sweep-two-stage-live"});
  cmd->callback([a, cmd] {
    a->waypoints_given = cmd->count("--waypoints") > 0;
    std::ostringstream line;
    line << "ecml eval";
    for (const auto* opt : cmd->get_options())
      for (const auto& r : opt->results()) line << " " << opt->get_name() << " " << r;
    a->options.command_line = line.str();
    Run(*a);
  });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
