/// `ecml localize`'s flags: the options most runs need first, then the groups that tune the models,
/// the search, the cascade, the inputs and the reliability thresholds.
#include "cascade_flags.h"
#include "command.h"
#include "localize_args.h"
#include "reliability_flags.h"
#include "ecml/core/defaults.h"

namespace ecml::app {

void AddLocalizeFlags(CLI::App* cmd, LocalizeArgs* a) {
  localize::LocalizerOptions& l = a->localizer;
  search::SearchOptions& o = l.options;
  cmd->add_option("--map", a->map, "satellite map: GeoTIFF, MBTiles, PNG/JPEG + world file, ... or a plain image with --map-mpp");
  cmd->add_option("--scan", a->scan, "lidar scan: KITTI .bin, .pcd, .npy or .las (sensor frame: x forward, y left, z up)");
  cmd->add_option("--heading", a->heading_deg,
                  "heading prior, degrees counter-clockwise from east (KITTI OXTS yaw), the vehicle's +x axis; "
                  "none: the full circle is searched");
  cmd->add_option("--heading-tolerance", l.heading_tolerance_deg, "search the prior ± this many degrees, at 1 degree steps")
      ->capture_default_str();
  cmd->add_option("--oxts", a->oxts, "take the heading prior from this OXTS record's yaw (its position is ignored)");
  cmd->add_option("--model", l.model,
                  "model file (.ecml), searched alone unless --ensemble-with; default: the shipped models/siamese.ecml "
                  "pooled with models/siamese-context96-v2.ecml (dense: every pose scored at once, each model seen "
                  "twice, as given and turned half way, see --test-time-turns; --model FILE searches FILE alone, "
                  "a dense one at four quarter turns). "
                  "A CCT (e.g. models/ecml-ct.ecml) refines the dense model's proposals under --search cascade");
  EnumNamesOf(cmd->add_option("--search", l.search,
                              "search method: cascade (a dense model proposes over every pose, --model refines the "
                              "best --proposals neighbourhoods), two-stage (paper Sec. III-D) or exhaustive; a dense "
                              "--model (siamese) alone is searched exhaustively under cascade"),
              l.search);
  cmd->add_option("--ensemble-with", l.ensemble_with,
                  "pool these models' energies with --model's (an ensemble: the mean of each model's energy over "
                  "its temperature, posterior at temperature 1; repeatable; a folder stands for its .ecml files, "
                  "e.g. models/siamese-ensemble: more accurate on unseen places, K times the cost; given, it replaces "
                  "the default partner models/siamese-context96-v2.ecml); the models must "
                  "share tile size and resolution")
      ->check(CLI::ExistingPath);
  cmd->add_option("--test-time-turns", l.test_time_turns,
                  "also score the map and scan turned by quarter turns and pool the views' energies (1: none, 2: "
                  "and the half turn, 4: every quarter turn; test-time augmentation at N times the cost); 0: 2 "
                  "for the default pair, 4 for another dense model, 1 for the cascade")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1, 2, 4}));
  cmd->add_flag("--test-time-mirror", l.test_time_mirror,
                "also score the mirrored views (map flipped east-west, scan left-right) and pool them (twice the cost)");
  cmd->add_option("--proposal-model", l.proposal_model,
                  "cascade: the dense proposal model (.ecml, ecml train --model siamese); default: the shipped "
                  "models/siamese.ecml pooled with models/siamese-context96-v2.ecml, two views each, as the "
                  "dense search alone pools them");
  cmd->add_option("--proposal-ensemble-with", l.proposal_ensemble_with,
                  "cascade: dense models (files or folders) pooled with --proposal-model's proposals (repeatable)")
      ->check(CLI::ExistingPath);
  cmd->add_option("--proposal-test-time-turns", l.proposal_test_time_turns,
                  "cascade: views of each proposal model, 1, 2 or 4 (default: 2 for the shipped pair, 4 for a "
                  "--proposal-model alone)")
      ->check(CLI::IsMember({1, 2, 4}));
  cmd->add_option("--proposal-pool-weight", l.cascade.proposal_weight,
                  "cascade: each refined pose's energy is --model's over its temperature plus this weight times the "
                  "pooled proposal energy (log-linear pooling; 0: --model's energy alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  AddCascadePoseFlag(cmd, &l.cascade.pose, "cascade: ");
  cmd->add_option("--proposals", l.cascade.proposals, "cascade: N distinct proposal poses refined by --model")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-px", l.cascade.radius_px,
                  "cascade: refine +- this many pixels around each proposal, at 1 px")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-deg", l.cascade.radius_deg,
                  "cascade: refine +- this many degrees around each proposal, at 1 deg")
      ->capture_default_str();
  cmd->add_option("--proposal-nms-px", l.cascade.nms_px,
                  "cascade: proposals closer than this many pixels count as one")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object instead of the readable summary");
  cmd->add_option("--max-points", l.read_limits.max_points,
                  "refuse a scan whose header claims more points than this, before allocating them (a corrupt or "
                  "hostile file); at most the default")
      ->capture_default_str()
      ->check(Within(1, static_cast<double>(io::ReadLimits::kMostPoints)));
  cmd->add_option("--max-map-pixels", l.max_map_pixels,
                  "refuse a map whose working grid (at the model's resolution) would have more pixels than this, "
                  "before allocating it (12 bytes a pixel)")
      ->capture_default_str()
      ->check(Within(1, 1e12));
  cmd->add_option("--map-mpp", l.map_mpp, "metres per pixel of a map without georeference (plain image)");
  cmd->add_option("--batch", a->batch,
                  "CSV manifest with columns map,scan,heading_deg (empty heading: full circle; paths relative to "
                  "the manifest): one JSON line per frame");
  cmd->add_option("--drive", a->drive,
                  "KITTI raw drive folder (with --map): heading prior from each frame's OXTS yaw, error_m from its "
                  "OXTS position; one JSON line per frame");
  cmd->add_option("--heading-noise", a->heading_noise_deg, "with --drive: add uniform ± this many degrees to the prior")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "with --drive: seed of the heading noise")->capture_default_str();
  cmd->add_option("--max-frames", a->max_frames, "with --drive: localize at most this many frames (0: all)")
      ->capture_default_str();
  cmd->add_option("--stride-px", o.stride_px, "two-stage: coarse stride m over positions, pixels")->capture_default_str();
  cmd->add_option("--stride-deg", o.stride_deg, "two-stage: coarse stride n over headings, degrees")->capture_default_str();
  cmd->add_option("--top-k", o.top_k, "two-stage: coarse poses whose neighbourhoods are refined")->capture_default_str();
  cmd->add_option("--refine-px", o.refine_px, "two-stage: refinement radius, pixels (-1: stride-px - 1)")
      ->capture_default_str();
  cmd->add_option("--refine-deg", o.refine_deg, "two-stage: refinement radius, degrees (-1: stride-deg - 1)")
      ->capture_default_str();
  cmd->add_option("--batch-size", o.batch_size, "poses scored per model call")->capture_default_str();
  cmd->add_option("--max-kept-poses", o.max_kept_poses,
                  "dense ensembles (the default): poses whose energies are kept for the posterior's confidence and "
                  "hypotheses (the lowest; 0: all); the other poses count in its sums only, so memory does not grow "
                  "with the map")
      ->capture_default_str();
  cmd->add_option("--window-positions", o.window_positions,
                  "dense ensembles (the default): score maps in windows of at most this many tile positions a side, "
                  "each over its own crop (0: the whole map at once)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--roi", l.roi, "search only tile centres inside X0,Y0,X1,Y1 (MAP's own pixels)")->delimiter(',');
  cmd->add_option("--temperature", l.temperature, "Boltzmann temperature of the posterior (default: the model file's)");
  cmd->add_option("--threads", l.threads, "CPU threads for the model (0: LibTorch's default)")->capture_default_str();
  EnumNamesOf(cmd->add_option("--precision", l.precision,
                              "model arithmetic: auto (bf16 where the CPU has AMX or AVX512-BF16, else fp32), fp32 or bf16"),
              l.precision);
  cmd->add_option("--mount-height-m", l.mount_height_m,
                  "every model's BEV keeps the points higher than this above the scan's fitted ground plane: what the "
                  "paper's z > 0 keeps for a sensor mounted this high (the training sensor's height), from a sensor at "
                  "any height; 0: z > 0 in the sensor frame; default: each model file's own (mount_height_m)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_flag("--map-standardize", l.map_standardize,
                "dense models (the default, siamese, rsl): normalise the map's colours by its own per-channel mean and "
                "spread instead of the training imagery's, for imagery unlike the training imagery (another sensor, "
                "season, colour balance); models that score tiles are unchanged");
  cmd->add_option("--template-turn-deg", l.template_turn_deg,
                  "dense models: score each heading from the BEV at the nearest multiple of 2 x this angle, its "
                  "lidar template turned by the difference (one lidar-tower pass per anchor instead of per "
                  "heading; 0: every heading's BEV through the tower)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, kMaxTemplateTurnDeg));
  cmd->add_option("--heatmap", a->heatmap,
                  "write the energy surface (minimum over heading; bright = low energy) over the map as a PNG "
                  "(the map's working grid, north up; with the cascade: the proposal model's surface)");
  cmd->add_option("--overlay", a->overlay,
                  "write the map with the scan's BEV at the estimate (red) and the --truth tile (green) as a PNG");
  cmd->add_option("--truth", a->truth,
                  "ground-truth position X,Y in the CRS of the map's file, in its units (metres, feet or degrees as "
                  "the file has them): adds error_m")
      ->delimiter(',');
  cmd->add_option("--truth-latlon", a->truth_latlon, "ground-truth position LAT,LON (WGS84 degrees): adds error_m")
      ->delimiter(',')
      ->expected(2)
      ->excludes("--truth");
  cmd->add_option("--truth-from-oxts", a->truth_oxts,
                  "ground-truth position from this OXTS record's latitude and longitude (a KITTI drive's GPS, read "
                  "for the comparison only): adds error_m")
      ->excludes("--truth")
      ->excludes("--truth-latlon");
  cmd->add_flag("--no-progress", a->no_progress, "no progress bars on stderr");
  cmd->add_flag("--require-reliable", a->require_reliable,
                "exit with status 3 when a fix is unreliable (\"reliable\": false; with --batch/--drive: any frame)");
  AddReliabilityFlags(cmd, &l.reliability);
  // Ranges, choices and the options that exclude each other, checked by CLI11 before any work.
  cmd->get_option("--heading")->check(Within(-360, 360));
  cmd->get_option("--heading-tolerance")->check(Within(0, 360));
  cmd->get_option("--heading-noise")->check(Within(0, 180));
  cmd->get_option("--temperature")->check(Positive());
  cmd->get_option("--roi")->expected(4);
  cmd->get_option("--truth")->expected(2);
  CLI::Option* batch = cmd->get_option("--batch");
  CLI::Option* drive = cmd->get_option("--drive");
  batch->excludes(drive);
  // --batch and --drive carry their own scans and headings; images and a truth are for one scan.
  for (const char* single : {"--scan", "--heading", "--oxts", "--heatmap", "--overlay", "--truth", "--truth-latlon",
                             "--truth-from-oxts"})
    cmd->get_option(single)->excludes(batch)->excludes(drive);
  cmd->get_option("--heading")->excludes("--oxts");
  a->command = cmd;
  Group(cmd, "Many scans", {"--batch", "--drive", "--heading-noise", "--seed", "--max-frames"});
  Group(cmd, "Models", {"--model", "--ensemble-with", "--test-time-turns", "--test-time-mirror", "--precision",
                        "--threads", "--mount-height-m", "--map-standardize", "--template-turn-deg", "--temperature"});
  Group(cmd, "Search", {"--search", "--stride-px", "--stride-deg", "--top-k", "--refine-px", "--refine-deg",
                        "--batch-size", "--max-kept-poses", "--window-positions", "--roi"});
  Group(cmd, "Cascade (a CCT --model refining dense proposals)",
        {"--proposal-model", "--proposal-ensemble-with", "--proposal-test-time-turns", "--proposal-pool-weight",
         "--cascade-pose", "--proposals", "--proposal-radius-px", "--proposal-radius-deg", "--proposal-nms-px"});
  Group(cmd, "Inputs", {"--map-mpp", "--max-points", "--max-map-pixels"});
  Group(cmd, "Reliability", {"--require-reliable", "--reliable-min-confidence", "--reliable-max-rival",
                             "--reliable-min-bev-pixels", "--reliable-min-texture"});
  NameFields(cmd, {{"source_mpp", "--map-mpp"}, {"max_pixels", "--max-map-pixels"}, {"model", "--model"},
                   {"search", "--search"}, {"ensemble_with", "--ensemble-with"},
                   {"test_time_turns", "--test-time-turns"}, {"test_time_mirror", "--test-time-mirror"},
                   {"proposal_model", "--proposal-model"}, {"proposal_ensemble_with", "--proposal-ensemble-with"}});
}

}  // namespace ecml::app
