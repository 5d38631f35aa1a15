/// `ecml eval`'s flags: the data or a protocol, the methods and their models, the waypoints, the
/// search, the cascade and the sweeps.
#include <string>

#include "cascade_flags.h"
#include "command.h"
#include "eval_args.h"
#include "ecml/core/defaults.h"
#include "ecml/localize/shipped_models.h"

namespace ecml::app {

void AddEvalFlags(CLI::App* cmd, EvalArgs* a) {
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
  cmd->add_option_function<std::string>(
         "--search",
         [&o](const std::string& name) {
           o.method.search.reset();
           if (name != "default") o.method.search = ParseName<search::SearchKind>(name, "--search");
         },
         "search of the learned methods: default (dense models exhaustive, others two-stage as the paper), "
         "exhaustive, two-stage, cascade (a dense --proposal-model proposes, the method refines)")
      ->check(CLI::IsMember({"default", "exhaustive", "two-stage", "cascade"}))
      ->type_name("default|exhaustive|two-stage|cascade")
      ->default_str("default");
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
}

}  // namespace ecml::app
