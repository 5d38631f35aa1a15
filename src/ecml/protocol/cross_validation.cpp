#include "ecml/protocol/cross_validation.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>

#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/eval/calibration.h"
#include "ecml/eval/table_format.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/localize/localizer.h"
#include "ecml/protocol/places.h"
#include "ecml/track/drive_tracker.h"

namespace ecml::protocol {
namespace {

namespace fs = std::filesystem;
using eval::Num;
using eval::Pct;

/// How the fold's test place is kept from its training places, in words.
std::string HeldOut(const ProtocolSpec& spec, const Fold& fold) {
  const Place& test = spec.place(fold.test);
  switch (test.kind) {
    case PlaceKind::kRoute:
      return "another place, real lidar";
    case PlaceKind::kRasterCrop: {
      const double gap = CheckWrittenGap(spec, fold);
      return gap < 0 ? "another raster" : "gap " + Num(gap, 0) + " m";
    }
    case PlaceKind::kProcedural: {
      for (const std::string& t : fold.train) {
        const Place& p = spec.place(t);
        if (p.kind == PlaceKind::kProcedural && p.world_kind == test.world_kind) return "seed (kind trained on)";
      }
      return "kind";
    }
  }
  return "";
}

std::vector<const Fold*> SelectFolds(const ProtocolSpec& spec, const ProtocolRunOptions& o) {
  std::vector<const Fold*> out;
  const std::set<std::string> wanted(o.folds.begin(), o.folds.end());
  for (const std::string& name : wanted) spec.fold(name);  // an unknown name fails here
  for (const Fold& f : spec.folds)
    if (wanted.empty() || wanted.count(f.name)) out.push_back(&f);
  for (const auto& [fold, models] : o.fold_models) {
    spec.fold(fold);
    for (const auto& [method, file] : models)
      if (std::find(o.eval.methods.begin(), o.eval.methods.end(), method) == o.eval.methods.end())
        Fail("`fold_models` ", fold, ":", method, "=", file, ": '", method, "' is not among `methods`");
  }
  return out;
}

eval::EvalOptions FoldOptions(const ProtocolSpec& spec, const ProtocolRunOptions& o, const Fold& fold,
                              std::vector<train::DriveSource> sources) {
  eval::EvalOptions e = o.eval;
  const eval::EvalProtocol base = e.protocol;
  e.protocol = spec.evaluation;
  e.protocol.tile_px = base.tile_px;
  e.protocol.mpp = base.mpp;
  e.sources = std::move(sources);
  e.report_dir = (fs::path(o.report_dir) / fold.name).string();
  const auto own = o.fold_models.find(fold.name);
  if (own != o.fold_models.end())
    for (const auto& [method, file] : own->second) {
      e.models[method] = file;
      if (method == "default") e.default_ensemble_with.clear();
    }
  return e;
}

/// The first `drives` drives of a fold's test place tracked with the fold's `default` model (or
/// the shipped pair), every frame also localized alone.
TrackedFold TrackFold(const eval::EvalOptions& e, const std::vector<train::DriveSource>& sources, int drives) {
  const auto start = std::chrono::steady_clock::now();
  localize::LocalizerOptions lo;
  const auto model = e.models.find("default");
  if (model != e.models.end()) lo.model = model->second;
  lo.ensemble_with = e.default_ensemble_with;
  lo.threads = e.threads;
  lo.progress = false;
  localize::Localizer localizer(lo);
  TrackedFold t;
  const double wrong_px = 10.0;
  for (const train::DriveSource& source : sources) {
    if (static_cast<int>(t.drives) >= drives) break;
    const io::KittiDrive drive = io::ReadKittiDrive(source.drive);
    if (drive.frames.empty()) continue;
    const geo::SatelliteMap& map = localizer.Map(source.map);
    track::DriveTrackerOptions options;
    options.one_shot = true;
    options.filter.initial_headings.prior_deg = RadToDeg(drive.frames.front().oxts.yaw);
    track::DriveTracker tracker(localizer, map, options);
    std::vector<double> tracked, one_shot;
    for (std::size_t i = 0; i < drive.frames.size(); ++i) {
      const track::TrackedFrame f = tracker.Step(drive.frames[i]);
      if (i < 10 || !f.error_m || !f.one_shot_error_m) continue;
      const double e_px = *f.error_m / map.mpp();
      tracked.push_back(e_px);
      one_shot.push_back(*f.one_shot_error_m / map.mpp());
      if (e_px > wrong_px) {
        ++t.wrong, t.wrong_flagged += !f.reliable;
      } else {
        ++t.good, t.good_flagged += !f.reliable;
      }
    }
    ++t.drives;
    t.tracked_px.insert(t.tracked_px.end(), tracked.begin(), tracked.end());
    t.one_shot_px.insert(t.one_shot_px.end(), one_shot.begin(), one_shot.end());
    std::vector<double> sorted = one_shot;
    std::sort(sorted.begin(), sorted.end());
    if (!sorted.empty() && sorted[sorted.size() / 2] <= 5.0)
      t.tracked_where_one_shot_good_px.insert(t.tracked_where_one_shot_good_px.end(), tracked.begin(), tracked.end());
    log::Info("protocol: tracked ", source.drive, " (", t.drives, " of ", drives, ")");
  }
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return t;
}

std::string MeanMedian(std::vector<double> v) {
  if (v.empty()) return "-";
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  return Num(sum / static_cast<double>(v.size())) + " / " + Num(v[v.size() / 2]);
}

std::string Within5(const std::vector<double>& v) {
  if (v.empty()) return "-";
  return Pct(static_cast<double>(std::count_if(v.begin(), v.end(), [](double x) { return x <= 5.0; })) /
             static_cast<double>(v.size()));
}

/// The "Tracked along drives" section of table.md (empty when no fold was tracked).
std::string TrackedMarkdown(const ProtocolResult& r) {
  std::string s;
  for (const auto& f : r.folds) {
    if (!f.tracked) continue;
    const TrackedFold& t = *f.tracked;
    if (s.empty())
      s = "## Tracked along drives\n\n`ecml track` (the fold's `default` model, compass at the start ±10 deg) on the "
          "first drives of each fold's test place, the one-shot search of every frame beside it (at the dead-reckoned "
          "compass ±10 deg, on the whole place map); frames from the tenth of each drive on, errors in pixels.\n\n"
          "| fold | role | drives | frames | one-shot mean / median px | one-shot within 5 px | tracked mean / median px "
          "| tracked within 5 px | tracked within 5 px where the drive's one-shot median is within 5 px | wrong (> 10 px) "
          "flagged | good flagged | seconds |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    s += "| " + f.fold.name + " | " + FoldRoleName(f.fold.role) + " | " + std::to_string(t.drives) + " | " +
         std::to_string(t.tracked_px.size()) + " | " + MeanMedian(t.one_shot_px) + " | " + Within5(t.one_shot_px) +
         " | " + MeanMedian(t.tracked_px) + " | " + Within5(t.tracked_px) + " | " +
         (t.tracked_where_one_shot_good_px.empty()
              ? std::string("-")
              : Within5(t.tracked_where_one_shot_good_px) + " of " + std::to_string(t.tracked_where_one_shot_good_px.size())) +
         " | " + std::to_string(t.wrong_flagged) + " of " + std::to_string(t.wrong) + " | " +
         std::to_string(t.good_flagged) + " of " + std::to_string(t.good) + " | " + Num(t.seconds, 0) + " |\n";
  }
  return s.empty() ? s : s + "\n";
}

const std::vector<std::string>& Columns() {
  static const std::vector<std::string> c{
      "fold", "role", "held out by", "method", "waypoints", "error px (mean / median)", "within 5 px", "within 10 px",
      "e_theta deg (mean)", "random px", "wrong (> 10 px) flagged", "good fixes flagged"};
  return c;
}

std::vector<std::string> Cells(const FoldResult& f, const eval::MethodRow& row) {
  const std::string role = FoldRoleName(f.fold.role);
  if (!row.ran) return {f.fold.name, role, f.held_out, row.name, "0", "skipped: " + row.description, "-", "-", "-", "-", "-", "-"};
  const eval::MethodSummary& s = row.summary;
  return {f.fold.name, role, f.held_out, row.name, std::to_string(s.waypoints),
          Num(s.error_px.mean) + " / " + Num(s.error_px.median), Pct(s.within_5_px), Pct(s.within_10_px),
          Num(s.error_deg.mean), Num(s.random_error_px),
          eval::FlaggedCell(s.wrong_flagged, s.wrong, s.assessed), eval::FlaggedCell(s.good_flagged, s.good, s.assessed)};
}

const eval::MethodRow* RowOf(const FoldResult& f, const std::string& method) {
  for (const auto& r : f.result.rows)
    if (r.name == method && r.ran && r.summary.waypoints > 0) return &r;
  return nullptr;
}

std::vector<std::string> MethodsOf(const ProtocolResult& r) {
  std::vector<std::string> out;
  for (const auto& f : r.folds)
    for (const auto& row : f.result.rows)
      if (std::find(out.begin(), out.end(), row.name) == out.end()) out.push_back(row.name);
  return out;
}

/// One line per method: its worst fold over every role, its worst test fold, its real routes.
std::vector<std::vector<std::string>> WorstRows(const ProtocolSpec& spec, const ProtocolResult& r) {
  std::vector<std::vector<std::string>> rows;
  auto describe = [](const FoldResult* f, const std::string& method) -> std::string {
    if (!f) return "-";
    const eval::MethodSummary& s = RowOf(*f, method)->summary;
    return f->fold.name + ": " + Num(s.error_px.mean) + " px, " + Pct(s.within_5_px) + " within 5 px";
  };
  for (const std::string& m : MethodsOf(r)) {
    std::string routes;
    for (const auto& f : r.folds)
      if (spec.place(f.fold.test).kind == PlaceKind::kRoute && RowOf(f, m))
        routes += (routes.empty() ? "" : "; ") + describe(&f, m);
    rows.push_back({m, describe(WorstFold(spec, r, m, {FoldRole::kValidation, FoldRole::kTest}), m),
                    describe(WorstFold(spec, r, m, {FoldRole::kTest}), m), routes.empty() ? "-" : routes});
  }
  return rows;
}

std::string Thresholds(const search::ReliabilityThresholds& t) {
  return "confidence < " + Num(t.min_confidence) + ", rival ratio >= " + Num(t.max_rival_ratio) + ", BEV pixels < " +
         std::to_string(t.min_bev_pixels);
}

std::string Shares(const eval::FlagShares& s) {
  return eval::FlaggedCell(s.wrong_flagged, s.wrong, s.wrong + s.good) + " / " +
         eval::FlaggedCell(s.good_flagged, s.good, s.wrong + s.good);
}

/// Lost detection per learned method: the thresholds in use and those calibrated on the method's
/// validation folds, each replayed on every fold (wrong fixes flagged / good fixes flagged).
std::string LostDetectionMarkdown(const ProtocolSpec& spec, const ProtocolResult& r,
                                  const search::ReliabilityThresholds& in_use) {
  const double tolerance = spec.evaluation.heading_noise_deg;
  std::string s = "## Lost detection\n\nWrong fixes (> " + Num(eval::kWrongFixPx, 0) +
                  " px) flagged unreliable / good fixes flagged, replayed from each fix's recorded evidence: with the "
                  "thresholds in use (" + Thresholds(in_use) + ") and with those calibrated on the method's validation "
                  "folds (the most wrong fixes flagged with at most 30% of the good ones).\n\n";
  bool any = false;
  for (const std::string& m : MethodsOf(r)) {
    std::vector<eval::WaypointResult> validation;
    for (const auto& f : r.folds)
      if (const eval::MethodRow* row = RowOf(f, m); row && f.fold.role == FoldRole::kValidation)
        validation.insert(validation.end(), row->results.begin(), row->results.end());
    const eval::FlagShares assessed = eval::ReplayReliability(validation, in_use, tolerance);
    if (assessed.wrong + assessed.good == 0) continue;  // nothing assessed (a method without a posterior)
    const search::ReliabilityThresholds calibrated = eval::CalibrateReliability(validation, tolerance, in_use);
    s += "### " + m + "\n\nCalibrated: " + Thresholds(calibrated) + ".\n\n| fold | role | in use | calibrated |\n| --- | --- | --- | --- |\n";
    for (const auto& f : r.folds)
      if (const eval::MethodRow* row = RowOf(f, m))
        s += "| " + f.fold.name + " | " + FoldRoleName(f.fold.role) + " | " +
             Shares(eval::ReplayReliability(row->results, in_use, tolerance)) + " | " +
             Shares(eval::ReplayReliability(row->results, calibrated, tolerance)) + " |\n";
    s += "\n";
    any = true;
  }
  return any ? s : "";
}

void WriteProtocolReport(const ProtocolSpec& spec, const ProtocolResult& r, const std::string& dir) {
  WriteFileAtomic((fs::path(dir) / "table.md").string(), ProtocolTableMarkdown(spec, r));
  std::string csv;
  std::vector<std::string> header = Columns();
  header.push_back("land use");
  header.push_back("model");
  for (std::size_t i = 0; i < header.size(); ++i) csv += (i ? "," : "") + eval::CsvCell(header[i]);
  csv += "\n";
  std::vector<std::vector<std::string>> html_rows;
  for (const auto& f : r.folds)
    for (const auto& row : f.result.rows) {
      std::vector<std::string> cells = Cells(f, row);
      html_rows.push_back(cells);
      cells.push_back(f.fold.land_use);
      cells.push_back(row.description);
      for (std::size_t i = 0; i < cells.size(); ++i) csv += (i ? "," : "") + eval::CsvCell(cells[i]);
      csv += "\n";
    }
  WriteFileAtomic((fs::path(dir) / "table.csv").string(), csv);
  std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>ecml eval: protocol " + eval::HtmlEscape(spec.name) +
      "</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
      "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
      "th{background:#eee}td:first-child{text-align:left}</style></head>\n<body>\n<h1>Protocol " +
      eval::HtmlEscape(spec.name) + "</h1>\n<p>" + eval::HtmlEscape(spec.file) + ": " + std::to_string(r.folds.size()) +
      " folds, " + std::to_string(spec.evaluation.waypoints) + " waypoints each (at most), " +
      std::to_string(spec.evaluation.map_px) + "-px maps, compass &plusmn;" + Num(spec.evaluation.heading_noise_deg, 0) +
      "&deg;. Errors in pixels of the working resolution.</p>\n<h2>Worst fold</h2>\n" +
      eval::HtmlTable({"method", "worst fold (validation and test)", "worst test fold", "real route"}, WorstRows(spec, r)) +
      "<h2>Every fold</h2>\n" + eval::HtmlTable(Columns(), html_rows) + "<h2>Folds</h2>\n<ul>\n";
  for (const auto& f : r.folds)
    html += "<li><a href=\"" + eval::HtmlEscape(f.fold.name) + "/report.html\">" + eval::HtmlEscape(f.fold.name) +
            "</a> (" + FoldRoleName(f.fold.role) + "): " + eval::HtmlEscape(f.fold.land_use) + "; test place " +
            eval::HtmlEscape(f.fold.test) + ", held out by " + eval::HtmlEscape(f.held_out) + "</li>\n";
  html += "</ul>\n</body></html>\n";
  WriteFileAtomic((fs::path(dir) / "report.html").string(), html);
}

}  // namespace

const FoldResult* WorstFold(const ProtocolSpec& spec, const ProtocolResult& result, const std::string& method,
                            const std::vector<FoldRole>& roles) {
  const FoldResult* worst = nullptr;
  for (const auto& f : result.folds) {
    if (spec.place(f.fold.test).kind == PlaceKind::kRoute) continue;
    if (std::find(roles.begin(), roles.end(), f.fold.role) == roles.end()) continue;
    const eval::MethodRow* row = RowOf(f, method);
    if (row && (!worst || row->summary.error_px.mean > RowOf(*worst, method)->summary.error_px.mean)) worst = &f;
  }
  return worst;
}

std::string ProtocolTableMarkdown(const ProtocolSpec& spec, const ProtocolResult& r) {
  std::string s = "# ecml eval --protocol " + spec.file + "\n\nProtocol `" + spec.name + "`: " +
                  std::to_string(r.folds.size()) + " folds, at most " + std::to_string(spec.evaluation.waypoints) +
                  " waypoints each, " + std::to_string(spec.evaluation.map_px) + "-px maps, compass ±" +
                  Num(spec.evaluation.heading_noise_deg, 0) +
                  " deg. Errors in pixels of the working resolution. The worst fold is over the folds of prepared "
                  "worlds (validation and test); a real route is a row of its own.\n\n## Worst fold\n\n"
                  "| method | worst fold (validation and test) | worst test fold | real route |\n| --- | --- | --- | --- |\n";
  for (const auto& row : WorstRows(spec, r)) s += "| " + row[0] + " | " + row[1] + " | " + row[2] + " | " + row[3] + " |\n";
  s += "\n## Every fold\n\n|";
  for (const auto& c : Columns()) s += " " + c + " |";
  s += "\n|";
  for (std::size_t i = 0; i < Columns().size(); ++i) s += " --- |";
  s += "\n";
  for (const auto& f : r.folds)
    for (const auto& row : f.result.rows) {
      s += "|";
      for (const auto& c : Cells(f, row)) s += " " + c + " |";
      s += "\n";
    }
  s += "\n" + TrackedMarkdown(r) + LostDetectionMarkdown(spec, r, r.reliability) + "## Folds\n\n";
  for (const auto& f : r.folds) {
    s += "- `" + f.fold.name + "` (" + FoldRoleName(f.fold.role) + "): " + f.fold.land_use + ". Test place `" +
         f.fold.test + "`, held out by " + f.held_out + "; trains on";
    for (const auto& t : f.fold.train) s += " `" + t + "`";
    s += ". Report: `" + f.fold.name + "/report.html`.\n";
    for (const auto& row : f.result.rows) s += "  - `" + row.name + "`: " + row.description + "\n";
  }
  return s;
}

ProtocolResult RunProtocol(const ProtocolSpec& spec, const ProtocolRunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.report_dir.empty()) Fail("`report_dir` is required");
  const std::vector<const Fold*> folds = SelectFolds(spec, options);
  fs::create_directories(options.report_dir);
  ProtocolResult result;
  result.protocol = spec.name;
  result.reliability = options.eval.reliability;
  for (const Fold* fold : folds) {
    log::Info("protocol ", spec.name, ": fold ", fold->name, " (", FoldRoleName(fold->role), ", test place ", fold->test, ")");
    FoldResult f;
    f.fold = *fold;
    std::vector<train::DriveSource> sources = PreparePlace(spec, fold->test, options.eval.progress);
    f.held_out = HeldOut(spec, *fold);
    const eval::EvalOptions fold_options = FoldOptions(spec, options, *fold, sources);
    f.result = eval::RunEvaluation(fold_options);
    if (options.tracked_drives > 0 && spec.place(fold->test).kind != PlaceKind::kRoute)
      f.tracked = TrackFold(fold_options, sources, options.tracked_drives);
    result.folds.push_back(std::move(f));
    WriteProtocolReport(spec, result, options.report_dir);  // a report after every fold
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ecml::protocol
