/// `ecml localize`: where is the vehicle on the satellite map, and how sure is ecml (issue 5).
/// Reads the scan and the map, searches the learned energy (paper Sec. III-D), reports the
/// posterior of Eq. 3; batch modes load the model once and write one JSON line per frame.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "command.h"
#include "localize_report.h"
#include "search_bars.h"
#include "shipped_model.h"
#include "ecml/core/atomic_file.h"
#include "ecml/core/cpu.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/core/progress.h"
#include "ecml/io/image_io.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/manifest.h"
#include "ecml/io/oxts.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/compute.h"
#include "ecml/model/model_file.h"
#include "ecml/localize/ensemble.h"
#include "ecml/search/figures.h"
#include "ecml/localize/localize.h"
#include "ecml/search/placed_pose.h"
#include "ecml/search/posterior.h"
#include "ecml/search/reliability.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// The default is dense (kDefaultModel pooled with kDefaultPartner, shipped_model.h): on the
// held-out protocol it localizes unseen places, and the shipped ECML-CT's refinement made the
// cascade worse there (models/README.md). A CCT given with --model refines, in the cascade, the
// proposals of the shipped pair at its views (ResolvePool, as the dense search alone pools them);
// pooled with their energy (--proposal-pool-weight 1) it is even with the pair alone on the
// held-out protocol (models/README.md, "Session 20").
constexpr const char* kDefaultProposalModel = "siamese.ecml";

/// The exit status of --require-reliable when a fix is unreliable (an answer, not an error: 0 otherwise).
constexpr int kUnreliableExit = 3;

struct LocalizeArgs {
  const CLI::App* command = nullptr;  // for UserMessage
  // Inputs.
  std::string map, scan, model, proposal_model, oxts, batch, drive;
  std::vector<std::string> proposal_ensemble_with;  // dense models pooled with --proposal-model
  int proposal_test_time_turns = 0;                 // 0: the default (the pair's, or four for one model)
  std::vector<std::string> ensemble_with;  // model files or folders of them, pooled with --model
  std::optional<double> map_mpp;
  double max_map_pixels = geo::MapLoadOptions{}.max_pixels;
  io::ReadLimits read_limits;  // ceilings of the scan readers
  // Heading prior.
  std::optional<double> heading_deg;
  double heading_tolerance_deg = 10.0;
  double heading_noise_deg = 0.0;
  std::uint64_t seed = 0;
  int max_frames = 0;
  // Search.
  std::string search = "cascade";
  search::SearchOptions options;
  search::CascadeOptions cascade;
  std::vector<int> roi;
  std::optional<double> temperature;
  int threads = 0;
  int test_time_turns = 0;  // views per model: 1, 2 or 4 quarter turns of map and scan; 0: auto
  bool test_time_mirror = false;  // ... each also mirrored
  std::string precision = "auto";
  double template_turn_deg = kDefaultTemplateTurnDeg;  // dense models: turn a heading's lidar template up to this far
  // Outputs.
  bool json = false, no_progress = false, require_reliable = false;
  search::ReliabilityThresholds reliability;
  std::string heatmap, overlay;
  std::vector<double> truth;
};

/// One scan to localize.
struct Frame {
  std::string map, scan;
  std::optional<double> heading_deg;
  std::optional<EastNorth> truth_crs;  // --truth
  std::optional<LatLon> truth_lat_lon; // --drive: the frame's OXTS position (never used to search)
  json extra = json::object();         // fields echoed into the frame's JSON line
};

void CheckHeading(double deg, const std::string& what) {
  if (!std::isfinite(deg) || std::abs(deg) > 360.0) Fail(what, " must be within ±360 degrees, got ", deg);
}

/// Writes an image atomically (core/atomic_file.h): never half-written.
void WriteImageAtomically(const std::string& path, const Image& image) {
  WriteAtomically(path, [&](const std::string& tmp) { io::WriteImage(tmp, image); });
}

/// The frames of a --batch manifest (io/manifest.h).
std::vector<Frame> ManifestFrames(const std::string& path) {
  std::vector<Frame> frames;
  for (const io::ManifestEntry& e : io::ReadManifest(path)) {
    Frame f;
    f.map = e.map;
    f.scan = e.scan;
    f.heading_deg = e.heading_deg;
    f.extra["line"] = e.line;
    frames.push_back(std::move(f));
  }
  return frames;
}

std::vector<Frame> DriveFrames(const LocalizeArgs& a) {
  const io::KittiDrive drive = io::ReadKittiDrive(a.drive);
  if (drive.frames.empty()) Fail("drive ", a.drive, ": no frames");
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> noise(-a.heading_noise_deg, a.heading_noise_deg);
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < drive.frames.size(); ++i) {
    if (a.max_frames > 0 && frames.size() >= static_cast<std::size_t>(a.max_frames)) break;
    const io::KittiFrame& k = drive.frames[i];
    Frame f;
    f.map = a.map;
    f.scan = k.scan_path;
    const double yaw_deg = RadToDeg(k.oxts.yaw);
    f.heading_deg = yaw_deg + (a.heading_noise_deg > 0 ? noise(rng) : 0.0);
    f.truth_lat_lon = LatLon{k.oxts.lat, k.oxts.lon};
    f.extra["frame"] = i;
    f.extra["truth_heading_deg"] = yaw_deg;
    frames.push_back(std::move(f));
  }
  return frames;
}

class Localizer {
 public:
  explicit Localizer(const LocalizeArgs& a) : args_(a) {
    if (a.threads > 0) model::SetComputeThreads(a.threads);
    const std::string path =
        a.model.empty() ? ShippedModelPath(kDefaultModel, "pass --model or train one with ecml train") : a.model;
    net_ = model::LoadModelFile(path, torch::kCPU);
    net_->train(false);
    // auto: bf16 where the CPU has bf16 matrix instructions (AVX512-BF16, AMX), else fp32.
    if (a.precision == "bf16" || (a.precision == "auto" && ThisCpu().bf16))
      net_->set_precision(model::Precision::kBFloat16);
    net_->set_template_turn_deg(a.template_turn_deg);
    renderer_ = std::make_unique<bev::BevRenderer>(model::BevOptionsFor(net_->spec()));
    // The evidence and the overlay read the BEV of the tile itself, whatever context the model sees.
    bev::BevOptions tile_bev = renderer_->options();
    tile_bev.size_px = net_->tile_px();
    tile_renderer_ = std::make_unique<bev::BevRenderer>(tile_bev);
    // An ensemble: the other models' energies pooled with this one's (localize/ensemble.h).
    // The default (no --model, no --ensemble-with): the shipped pair and its views per model.
    const bool shipped_default = a.model.empty() && a.ensemble_with.empty();
    const Pool pool = ResolvePool(shipped_default, a.ensemble_with, a.test_time_turns, net_->dense());
    ensemble_files_ = pool.files;
    turns_ = pool.test_time_turns;
    if (!ensemble_files_.empty() || turns_ > 1 || a.test_time_mirror) {
      if (a.search == "cascade" && !net_->dense())
        Fail(ensemble_files_.empty() ? "--test-time-turns and --test-time-mirror" : "--ensemble-with",
             " pools energies searched exhaustively or in two stages, not the cascade's scorer: "
             "pass --search two-stage or exhaustive, or a dense --model (", path, " is a ", net_->spec().arch, ")");
      ensemble_.Add(*net_, path);
      for (const std::string& file : ensemble_files_) {
        std::shared_ptr<model::EnergyNet> other = model::LoadModelFile(file, torch::kCPU);
        other->train(false);
        other->set_precision(net_->precision());
        other->set_template_turn_deg(a.template_turn_deg);
        // A dense --model's pooled energy is searched exhaustively: a CCT member would score every pose.
        if (net_->dense() && !other->dense() && a.search == "cascade")
          Fail("--ensemble-with ", file, ": a ", other->spec().arch, " model pooled with the dense ", path,
               " would be searched over every pose; pass --search two-stage, or dense members only");
        ensemble_.Add(*other, file);
        member_nets_.push_back(std::move(other));
      }
      members_ = ensemble_.Views(turns_, a.test_time_mirror);  // names a file whose tiles differ
    }
    // The pooled energies are already over each member's temperature: the ensemble's posterior is at 1.
    temperature_ = a.temperature.value_or(members_.empty() ? net_->spec().temperature : 1.0);
    // The cascade: dense models propose, the model refines. A dense model alone needs no proposals.
    // The proposals are pooled as the dense search alone pools them: by default the shipped pair
    // at its views, else --proposal-model with --proposal-ensemble-with (ResolvePool).
    if (a.search == "cascade" && !net_->dense()) {
      const bool shipped_proposals = a.proposal_model.empty() && a.proposal_ensemble_with.empty();
      const std::string proposal_path =
          a.proposal_model.empty()
              ? ShippedModelPath(kDefaultProposalModel,
                                 "the cascade search needs a dense proposal model: pass --proposal-model (a model "
                                 "trained with ecml train --model siamese) or use --search two-stage")
              : a.proposal_model;
      const Pool proposal_pool =
          ResolvePool(shipped_proposals, a.proposal_ensemble_with, a.proposal_test_time_turns, /*dense=*/true);
      proposal_files_ = {proposal_path};
      proposal_files_.insert(proposal_files_.end(), proposal_pool.files.begin(), proposal_pool.files.end());
      proposal_turns_ = proposal_pool.test_time_turns;
      for (const std::string& file : proposal_files_) {
        std::shared_ptr<model::EnergyNet> p = model::LoadModelFile(file, torch::kCPU);
        p->train(false);
        p->set_precision(net_->precision());
        p->set_template_turn_deg(a.template_turn_deg);
        if (!p->dense())
          Fail(file == proposal_path ? "--proposal-model " : "--proposal-ensemble-with ", file, ": a ",
               p->spec().arch, " model; the cascade's proposals need a dense one (ecml train --model siamese)");
        proposal_ensemble_.Add(*p, file);
        proposal_nets_.push_back(std::move(p));
      }
      proposal_views_ = proposal_ensemble_.Views(proposal_turns_, false);
    }
  }

  /// Localizes one frame: its report, and the images when asked for.
  LocalizeReport Run(const Frame& f, bool progress) {
    const geo::SatelliteMap& map = Map(f.map);
    const PointCloud cloud = io::ReadPointCloud(f.scan, args_.read_limits);
    search::SearchOptions options = args_.options;
    // A dense model alone is searched exhaustively: one pass per heading scores every pose.
    const bool cascade = args_.search == "cascade" && !proposal_views_.empty();
    options.method = args_.search == "cascade" ? search::SearchMethod::kExhaustive : search::ParseSearchMethod(args_.search);
    options.headings = search::HeadingRange{f.heading_deg, args_.heading_tolerance_deg};
    if (progress) options.progress = SearchBars();
    if (!args_.roi.empty()) options.roi = Roi(map);
    options.posterior_temperature = temperature_;  // a large map's search sums its posterior as it goes
    search::SearchResult r, proposal_surface;  // the cascade's heatmap shows the proposal energy
    LocalizeReport report;
    double cascade_confidence = 0.0;
    double posterior_temperature = temperature_;
    if (cascade) {
      const search::CascadeOptions c = search::WithPooledProposals(args_.cascade, temperature_);
      posterior_temperature = search::RefinedPosteriorTemperature(c);
      search::CascadeResult cr =
          localize::LocalizeCascade(proposal_views_, *net_, *renderer_, cloud, map, options, c);
      cascade_confidence = search::CascadeConfidence(cr, map.mpp(), c.proposal_temperature);
      r = std::move(cr.result);
      proposal_surface.scored = std::move(cr.proposed);
      report.stages = cr.stages;
      report.cascade = CascadeReport{c.proposals, c.radius_px, c.radius_deg, c.nms_px, cr.coverage, 0.0,
                                     proposal_files_,   proposal_turns_,   c.proposal_weight};
    } else {
      bool all_dense = net_->dense();
      if (members_.empty()) {
        r = localize::Localize(*net_, *renderer_, cloud, map, options);
      } else {
        r = localize::LocalizeEnsemble(members_, cloud, map, options);
        for (const localize::EnsembleMember& m : members_) all_dense = all_dense && m.model->dense();
      }
      report.stages.push_back({all_dense ? "dense" : search::SearchMethodName(options.method), r.pairs_scored, r.seconds});
    }
    const search::Posterior post = search::ComputePosterior(r, map.mpp(), posterior_temperature);

    std::optional<PixelXY> truth_px;
    if (f.truth_crs) {
      truth_px = map.CrsToPixel(*f.truth_crs);
      report.error_m = search::PositionErrorM(map, PixelXY{r.best.x_px, r.best.y_px}, *f.truth_crs);
    } else if (f.truth_lat_lon && map.georeferenced()) {
      truth_px = map.LatLonToPixel(*f.truth_lat_lon);
      report.error_m = search::PositionErrorM(map, PixelXY{r.best.x_px, r.best.y_px}, map.PixelToCrs(*truth_px));
    }
    report.best = search::PlacePose(map, r.best.x_px, r.best.y_px, RadToDeg(r.best.heading_rad));
    if (map.georeferenced()) report.crs = map.crs_name();
    report.energy = r.energy;
    // The cascade's confidence: the proposal posterior's mass near the best pose (the scorer's own
    // posterior covers only the refined poses; its mass there times the coverage is reported too).
    report.confidence = cascade ? cascade_confidence : post.confidence;
    if (report.cascade) report.cascade->refine_confidence = post.confidence * report.cascade->coverage;
    report.posterior = post;
    for (const search::Hypothesis& h : post.hypotheses)
      report.hypotheses.push_back({search::PlacePose(map, h.x_px, h.y_px, h.heading_deg), h.energy, h.probability});
    report.pairs_scored = r.pairs_scored;
    report.seconds = r.seconds;
    report.search = cascade ? "cascade" : net_->dense() && args_.search == "cascade" ? "exhaustive"
                                                                                     : search::SearchMethodName(options.method);
    report.precision = net_->precision() == model::Precision::kBFloat16 ? "bf16" : "fp32";
    report.template_turn_deg = args_.template_turn_deg;
    report.ensemble_with = ensemble_files_;
    report.test_time_turns = turns_;
    report.test_time_mirror = args_.test_time_mirror;
    // Is it lost? The BEV at the best heading, the map's texture, the posterior's shape.
    const search::HeadingRange& range = options.headings;
    const double best_deg = RadToDeg(r.best.heading_rad);
    report.evidence = search::GatherReliabilityEvidence(
        post, report.confidence, tile_renderer_->Render(cloud, r.best.heading_rad), map_texture_, best_deg,
        range.prior_deg.value_or(best_deg), range.prior_deg ? range.tolerance_deg : 180.0);
    report.reliability = search::AssessReliability(report.evidence, args_.reliability);
    // Images last, each atomically: nothing is written unless the whole frame succeeded.
    if (!args_.heatmap.empty())
      WriteImageAtomically(args_.heatmap,
                           cascade ? search::EnergyHeatmap(proposal_surface, map.rgb(), 0)
                                   : search::EnergyHeatmap(r, map.rgb(), options.method == search::SearchMethod::kTwoStage
                                                                             ? options.stride_px - 1 : 0));
    if (!args_.overlay.empty())
      WriteImageAtomically(args_.overlay, search::PoseOverlay(map.rgb(), tile_renderer_->Render(cloud, r.best.heading_rad),
                                                              r.best, truth_px));
    return report;
  }

 private:
  const geo::SatelliteMap& Map(const std::string& path) {
    if (path != map_path_) {
      geo::MapLoadOptions o;
      o.mpp = net_->spec().mpp;
      o.source_mpp = args_.map_mpp;
      o.max_pixels = args_.max_map_pixels;
      o.progress = !args_.no_progress;
      map_ = geo::SatelliteMap::Load(path, o);
      map_path_ = path;
      map_texture_ = search::MapTexture(map_.rgb());
    }
    return map_;
  }

  /// --roi X0,Y0,X1,Y1 in MAP's own pixels -> tile centres of the working grid.
  search::RegionPx Roi(const geo::SatelliteMap& map) const {
    const PixelXY a = map.SourceToPixel(PixelXY{static_cast<double>(args_.roi[0]), static_cast<double>(args_.roi[1])});
    const PixelXY b = map.SourceToPixel(PixelXY{static_cast<double>(args_.roi[2]), static_cast<double>(args_.roi[3])});
    return search::RegionPx{static_cast<int>(std::ceil(std::min(a.x, b.x))), static_cast<int>(std::ceil(std::min(a.y, b.y))),
                            static_cast<int>(std::floor(std::max(a.x, b.x))), static_cast<int>(std::floor(std::max(a.y, b.y)))};
  }

  const LocalizeArgs& args_;
  std::shared_ptr<model::EnergyNet> net_;
  std::unique_ptr<bev::BevRenderer> renderer_;       // the model's input (ModelSpec::lidar_px)
  std::unique_ptr<bev::BevRenderer> tile_renderer_;  // the tile's BEV (tile_px)
  // The cascade's dense proposal models and their views (the Ensemble owns the views' renderers).
  std::vector<std::shared_ptr<model::EnergyNet>> proposal_nets_;
  std::vector<std::string> proposal_files_;
  int proposal_turns_ = 1;
  localize::Ensemble proposal_ensemble_;
  std::vector<localize::EnsembleMember> proposal_views_;
  std::vector<std::string> ensemble_files_;  // --ensemble-with, folders expanded
  std::vector<std::shared_ptr<model::EnergyNet>> member_nets_;
  localize::Ensemble ensemble_;                    // owns the members' renderers
  std::vector<localize::EnsembleMember> members_;  // --model first, then the files; empty: no ensemble
  double temperature_ = 1.0;
  int turns_ = 1;  // test-time quarter turns in effect
  std::string map_path_;
  double map_texture_ = 0;
  geo::SatelliteMap map_;
};

/// What CLI11's validators (Setup) cannot say: which inputs each mode needs, and the search
/// library's own option checks.
void CheckArgs(const LocalizeArgs& a) {
  const bool many = !a.batch.empty() || !a.drive.empty();
  if (a.batch.empty() && a.map.empty()) Fail("--map is required (except with --batch)");
  if (!many && a.scan.empty()) Fail("--scan is required (or use --batch / --drive)");
  search::ValidateSearchOptions(a.options);
  search::ValidateCascadeOptions(a.cascade);
}

/// Localizes every frame, one JSON line each; returns how many fixes were unreliable.
std::size_t RunMany(Localizer& localizer, const std::vector<Frame>& frames, bool progress, const CLI::App* command) {
  ProgressBar bar("localize", frames.size(), "frames", progress);
  std::size_t failed = 0, unreliable = 0;
  for (const Frame& f : frames) {
    json j;
    try {
      j = ToJson(localizer.Run(f, false));
    } catch (const Error& e) {
      j = json::object();
      j["error"] = UserMessage(command, e.what());
      ++failed;
    }
    json line = {{"map", f.map}, {"scan", f.scan}};
    line.update(f.extra);
    if (f.heading_deg) line["heading_prior_deg"] = *f.heading_deg;
    line.update(j);
    if (j.contains("reliable") && !j["reliable"].get<bool>()) ++unreliable;
    std::printf("%s\n", line.dump().c_str());
    std::fflush(stdout);
    bar.Advance(1, j.contains("error_m") ? "error " + std::to_string(j["error_m"].get<double>()) + " m" : "");
  }
  bar.Finish();
  if (failed > 0) Fail(failed, " of ", frames.size(), " frames failed (see their \"error\" fields)");
  return unreliable;
}

void Run(const LocalizeArgs& a) {
  CheckArgs(a);
  std::vector<Frame> frames;
  if (!a.batch.empty()) {
    frames = ManifestFrames(a.batch);
  } else if (!a.drive.empty()) {
    frames = DriveFrames(a);
  } else {
    Frame f;
    f.map = a.map;
    f.scan = a.scan;
    f.heading_deg = a.heading_deg;
    if (!a.oxts.empty()) {
      f.heading_deg = RadToDeg(io::ReadOxts(a.oxts).yaw);  // the position is ignored: no GPS
      CheckHeading(*f.heading_deg, "--oxts " + a.oxts + ": yaw");
    }
    if (!a.truth.empty()) f.truth_crs = EastNorth{a.truth[0], a.truth[1]};
    frames.push_back(f);
  }
  Localizer localizer(a);
  std::size_t unreliable = 0;
  if (frames.size() > 1 || !a.batch.empty() || !a.drive.empty()) {
    unreliable = RunMany(localizer, frames, !a.no_progress, a.command);
  } else {
    const LocalizeReport report = localizer.Run(frames[0], !a.no_progress);
    if (a.json)
      std::printf("%s\n", ToJson(report).dump().c_str());
    else
      std::printf("%s", Summary(frames[0].scan, frames[0].map, report).c_str());
    unreliable = report.reliability.reliable ? 0 : 1;
  }
  std::fflush(stdout);
  if (a.require_reliable && unreliable > 0) throw ExitStatus{kUnreliableExit};
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<LocalizeArgs>();
  CLI::App* cmd = root.add_subcommand(
      "localize", "Find the vehicle's pose on a satellite map from one lidar scan (no GPS), with a posterior");
  search::SearchOptions& o = a->options;
  cmd->add_option("--map", a->map, "satellite map: GeoTIFF, MBTiles, PNG/JPEG + world file, ... or a plain image with --map-mpp");
  cmd->add_option("--scan", a->scan, "lidar scan: KITTI .bin, .pcd, .npy or .las (sensor frame: x forward, y left, z up)");
  cmd->add_option("--heading", a->heading_deg,
                  "heading prior, degrees counter-clockwise from east (KITTI OXTS yaw), the vehicle's +x axis; "
                  "none: the full circle is searched");
  cmd->add_option("--heading-tolerance", a->heading_tolerance_deg, "search the prior ± this many degrees, at 1 degree steps")
      ->capture_default_str();
  cmd->add_option("--oxts", a->oxts, "take the heading prior from this OXTS record's yaw (its position is ignored)");
  cmd->add_option("--model", a->model,
                  "model file (.ecml), searched alone unless --ensemble-with; default: the shipped models/siamese.ecml "
                  "pooled with models/siamese-context96-v2.ecml (dense: every pose scored at once, each model seen "
                  "twice, as given and turned half way, see --test-time-turns; --model FILE searches FILE alone, "
                  "a dense one at four quarter turns). "
                  "A CCT (e.g. models/ecml-ct.ecml) refines the dense model's proposals under --search cascade");
  cmd->add_option("--search", a->search,
                  "search method: cascade (a dense model proposes over every pose, --model refines the best "
                  "--proposals neighbourhoods), two-stage (paper Sec. III-D) or exhaustive; a dense --model "
                  "(siamese) alone is searched exhaustively under cascade")
      ->capture_default_str();
  cmd->add_option("--ensemble-with", a->ensemble_with,
                  "pool these models' energies with --model's (an ensemble: the mean of each model's energy over "
                  "its temperature, posterior at temperature 1; repeatable; a folder stands for its .ecml files, "
                  "e.g. models/siamese-ensemble: more accurate on unseen places, K times the cost; given, it replaces "
                  "the default partner models/siamese-context96-v2.ecml); the models must "
                  "share tile size and resolution")
      ->check(CLI::ExistingPath);
  cmd->add_option("--test-time-turns", a->test_time_turns,
                  "also score the map and scan turned by quarter turns and pool the views' energies (1: none, 2: "
                  "and the half turn, 4: every quarter turn; test-time augmentation at N times the cost); 0: 2 "
                  "for the default pair, 4 for another dense model, 1 for the cascade")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1, 2, 4}));
  cmd->add_flag("--test-time-mirror", a->test_time_mirror,
                "also score the mirrored views (map flipped east-west, scan left-right) and pool them (twice the cost)");
  cmd->add_option("--proposal-model", a->proposal_model,
                  "cascade: the dense proposal model (.ecml, ecml train --model siamese); default: the shipped "
                  "models/siamese.ecml pooled with models/siamese-context96-v2.ecml, two views each, as the "
                  "dense search alone pools them");
  cmd->add_option("--proposal-ensemble-with", a->proposal_ensemble_with,
                  "cascade: dense models (files or folders) pooled with --proposal-model's proposals (repeatable)")
      ->check(CLI::ExistingPath);
  cmd->add_option("--proposal-test-time-turns", a->proposal_test_time_turns,
                  "cascade: views of each proposal model, 1, 2 or 4 (default: 2 for the shipped pair, 4 for a "
                  "--proposal-model alone)")
      ->check(CLI::IsMember({1, 2, 4}));
  cmd->add_option("--proposal-pool-weight", a->cascade.proposal_weight,
                  "cascade: each refined pose's energy is --model's over its temperature plus this weight times the "
                  "pooled proposal energy (log-linear pooling; 0: --model's energy alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--proposals", a->cascade.proposals, "cascade: N distinct proposal poses refined by --model")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-px", a->cascade.radius_px,
                  "cascade: refine +- this many pixels around each proposal, at 1 px")
      ->capture_default_str();
  cmd->add_option("--proposal-radius-deg", a->cascade.radius_deg,
                  "cascade: refine +- this many degrees around each proposal, at 1 deg")
      ->capture_default_str();
  cmd->add_option("--proposal-nms-px", a->cascade.nms_px,
                  "cascade: proposals closer than this many pixels count as one")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "print one JSON object instead of the readable summary");
  cmd->add_option("--max-points", a->read_limits.max_points,
                  "refuse a scan whose header claims more points than this, before allocating them (a corrupt or "
                  "hostile file); at most the default")
      ->capture_default_str()
      ->check(Within(1, static_cast<double>(io::ReadLimits::kMostPoints)));
  cmd->add_option("--max-map-pixels", a->max_map_pixels,
                  "refuse a map whose working grid (at the model's resolution) would have more pixels than this, "
                  "before allocating it (12 bytes a pixel)")
      ->capture_default_str()
      ->check(Within(1, 1e12));
  cmd->add_option("--map-mpp", a->map_mpp, "metres per pixel of a map without georeference (plain image)");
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
  cmd->add_option("--roi", a->roi, "search only tile centres inside X0,Y0,X1,Y1 (MAP's own pixels)")->delimiter(',');
  cmd->add_option("--temperature", a->temperature, "Boltzmann temperature of the posterior (default: the model file's)");
  cmd->add_option("--threads", a->threads, "CPU threads for the model (0: LibTorch's default)")->capture_default_str();
  cmd->add_option("--precision", a->precision,
                  "model arithmetic: auto (bf16 where the CPU has AMX or AVX512-BF16, else fp32), fp32 or bf16")
      ->capture_default_str();
  cmd->add_option("--template-turn-deg", a->template_turn_deg,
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
  cmd->add_option("--truth", a->truth, "ground-truth position E,N in the map's CRS, metres: adds error_m")->delimiter(',');
  cmd->add_flag("--no-progress", a->no_progress, "no progress bars on stderr");
  search::ReliabilityThresholds& t = a->reliability;
  cmd->add_flag("--require-reliable", a->require_reliable,
                "exit with status 3 when a fix is unreliable (\"reliable\": false; with --batch/--drive: any frame)");
  cmd->add_option("--reliable-min-confidence", t.min_confidence, "unreliable (flat-posterior) below this confidence")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--reliable-max-rival", t.max_rival_ratio,
                  "unreliable (multi-modal) when the second hypothesis has this share of the first one's probability")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--reliable-min-bev-pixels", t.min_bev_pixels,
                  "unreliable (few-points) below this many occupied BEV pixels at the best heading")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--reliable-min-texture", t.min_map_texture,
                  "unreliable (low-texture) below this mean grey gradient of the map")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  // Ranges, choices and the options that exclude each other, checked by CLI11 before any work.
  cmd->get_option("--heading")->check(Within(-360, 360));
  cmd->get_option("--heading-tolerance")->check(Within(0, 360));
  cmd->get_option("--heading-noise")->check(Within(0, 180));
  cmd->get_option("--temperature")->check(Positive());
  cmd->get_option("--precision")->check(CLI::IsMember({"auto", "fp32", "bf16"}));
  cmd->get_option("--search")->check(CLI::IsMember({"cascade", "two-stage", "exhaustive"}));
  cmd->get_option("--roi")->expected(4);
  cmd->get_option("--truth")->expected(2);
  CLI::Option* batch = cmd->get_option("--batch");
  CLI::Option* drive = cmd->get_option("--drive");
  batch->excludes(drive);
  // --batch and --drive carry their own scans and headings; images and a truth are for one scan.
  for (const char* single : {"--scan", "--heading", "--oxts", "--heatmap", "--overlay", "--truth"})
    cmd->get_option(single)->excludes(batch)->excludes(drive);
  cmd->get_option("--heading")->excludes("--oxts");
  a->command = cmd;
  NameFields(cmd, {{"source_mpp", "--map-mpp"}, {"max_pixels", "--max-map-pixels"}});
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
