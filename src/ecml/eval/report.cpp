#include "ecml/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "ecml/eval/table_format.h"
#include "ecml/io/image_io.h"
#include "ecml/report/plot.h"

namespace ecml::eval {
namespace fs = std::filesystem;
namespace {

std::string Triple(const Stats& s) { return Num(s.mean) + " / " + Num(s.median) + " / " + Num(s.std); }

const std::vector<std::string>& TableColumns() {
  static const std::vector<std::string> c{
      "method", "waypoints", "skipped", "e_x px (mean / median / std)", "e_y px (mean / median / std)",
      "error px (mean / median / std)", "e_theta deg (mean / median / std)", "within 3 px", "within 5 px",
      "within 10 px", "random px", "mean confidence", "fixes conf >= 0.5", "of them within 10 px", "SSIM",
      "PSNR dB", "wrong (> 10 px) flagged", "good fixes flagged"};
  return c;
}

/// One table row as cells (skipped methods: the reason in place of numbers).
std::vector<std::string> RowCells(const MethodRow& r) {
  if (!r.ran) {
    std::vector<std::string> cells(TableColumns().size(), "-");
    cells[0] = r.name;
    cells[1] = "0";
    cells[2] = r.description;
    return cells;
  }
  const MethodSummary& s = r.summary;
  return {r.name, std::to_string(s.waypoints), std::to_string(s.skipped), Triple(s.error_x_px), Triple(s.error_y_px),
          Triple(s.error_px), Triple(s.error_deg), Pct(s.within_3_px), Pct(s.within_5_px), Pct(s.within_10_px),
          Num(s.random_error_px), Num(s.mean_confidence, 3), std::to_string(s.confident_count),
          Pct(s.confident_within_10_px), s.ssim < -0.5 ? "-" : Num(s.ssim, 3), s.psnr_db < -0.5 ? "-" : Num(s.psnr_db),
          FlaggedCell(s.wrong_flagged, s.wrong, s.assessed), FlaggedCell(s.good_flagged, s.good, s.assessed)};
}


std::string ProtocolSentence(const EvalResult& r) {
  const EvalProtocol& p = r.protocol;
  std::ostringstream s;
  s << r.waypoints << " waypoints spread evenly over " << r.sources.size() << " drive(s); for each, a " << p.map_px
    << "-px map (" << Num(p.map_px * p.mpp, 0) << " m at " << p.mpp << " m/px) with the vehicle at a random offset, "
    << "heading prior = truth + U[-" << Num(p.heading_noise_deg, 0) << ", +" << Num(p.heading_noise_deg, 0)
    << "] deg searched at 1 deg, seed " << p.seed << ". Errors in map pixels; e_x east, e_y south (absolute). "
    << "random px: the mean error of a uniformly random position on the same maps. Calibration: the fixes with "
    << "confidence >= 0.5 and the share of them within 10 px. SSIM / PSNR: the posterior's expected tile "
    << "(its 64 most probable positions) against the true tile. Flagged: the fixes `ecml localize` would report "
    << "with \"reliable\": false (flat or multi-modal posterior, few BEV points, a textureless map, the heading at "
    << "the edge of the range), among the wrong ones (> 10 px) and among the good ones.";
  return s.str();
}

std::string SpeedCsv(const EvalResult& r) {
  std::string s = "method,search,median s/query,mean s/query,mean poses scored\n";
  for (const auto& row : r.rows)
    if (row.ran)
      s += CsvCell(row.name) + "," + CsvCell(row.description) + "," + Num(row.summary.median_seconds, 3) + "," +
           Num(row.summary.mean_seconds, 3) + "," + Num(row.summary.mean_pairs, 0) + "\n";
  return s;
}

std::vector<double> Column(const MethodRow& row, double WaypointResult::*field) {
  std::vector<double> v;
  for (const auto& r : row.results)
    if (!r.skipped) v.push_back(r.*field);
  return v;
}

/// The figures; returns their file names (under figures/) with captions.
std::vector<std::pair<std::string, std::string>> WriteFigures(const fs::path& dir, const EvalResult& result) {
  std::vector<std::pair<std::string, std::string>> figures;
  std::vector<report::Series> errors, headings, cdf, reliability;
  double max_error = 10;
  for (const auto& row : result.rows) {
    if (!row.ran || row.summary.waypoints == 0) continue;
    std::vector<double> e = Column(row, &WaypointResult::error_px);
    errors.push_back({row.name, {}, e});
    headings.push_back({row.name, {}, Column(row, &WaypointResult::error_deg)});
    for (double v : e) max_error = std::max(max_error, v);
    std::sort(e.begin(), e.end());
    report::Series c{row.name, {}, {}};
    for (std::size_t i = 0; i < e.size(); ++i) c.x.push_back(e[i]), c.y.push_back((i + 1.0) / e.size());
    cdf.push_back(c);
    report::Series rel{row.name, {}, {}};
    for (const auto& bin : row.summary.reliability)
      if (bin.count > 0) rel.x.push_back(bin.mean_confidence), rel.y.push_back(bin.within_10_px);
    if (!rel.x.empty()) reliability.push_back(rel);
  }
  if (errors.empty()) return figures;
  const fs::path fig = dir / "figures";
  fs::create_directories(fig);
  const auto save = [&](const std::string& name, const Image& image, const std::string& caption) {
    io::WriteImage((fig / name).string(), image);
    figures.emplace_back("figures/" + name, caption);
  };
  report::ChartOptions h;
  h.title = "Position error (Fig. 5)";
  h.x_label = "error, px (1 px = " + Num(result.protocol.mpp) + " m)";
  h.y_label = "share of waypoints";
  h.x_min = 0;
  h.x_max = std::ceil(max_error / 5.0) * 5.0;
  save("error_histogram.png", report::HistogramChart(errors, std::max(1.0, *h.x_max / 20.0), h),
       "Histogram of the position error per method (the paper's Fig. 5).");
  report::ChartOptions c;
  c.title = "Cumulative position error";
  c.x_label = "error, px";
  c.y_label = "share of waypoints within";
  c.x_min = 0, c.x_max = h.x_max, c.y_min = 0, c.y_max = 1;
  c.markers = false;
  save("error_cdf.png", report::LineChart(cdf, c), "Share of waypoints within a given position error.");
  report::ChartOptions hd;
  hd.title = "Heading error";
  hd.x_label = "error, deg";
  hd.y_label = "share of waypoints";
  hd.x_min = 0;
  hd.x_max = std::max(2.0, 2.0 * result.protocol.heading_noise_deg);
  save("heading_histogram.png", report::HistogramChart(headings, 1.0, hd), "Histogram of the heading error per method.");
  if (!reliability.empty()) {
    report::ChartOptions r;
    r.title = "Reliability of the confidence";
    r.x_label = "confidence (bin mean)";
    r.y_label = "share within 10 px";
    r.x_min = 0, r.x_max = 1, r.y_min = 0, r.y_max = 1;
    r.diagonal = true;
    save("reliability.png", report::LineChart(reliability, r),
         "Reliability diagram: waypoints binned by confidence (tenths), the share of each bin within 10 px; an honest "
         "confidence lies on or above the diagonal.");
  }
  return figures;
}

/// Per method: the example waypoints' pose overlays and energy maps as one montage, successes
/// (within 10 px) first. Returns (file, caption) of each montage.
std::vector<std::pair<std::string, std::string>> WriteMontages(const fs::path& dir, const EvalResult& result,
                                                               int examples) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& row : result.rows) {
    if (!row.ran) continue;
    std::vector<const WaypointResult*> shown;
    for (const auto& r : row.results)
      if (!r.skipped && r.index < examples && fs::exists(dir / "examples" / (ExampleStem(row.name, r.index) + "_pose.png")))
        shown.push_back(&r);
    if (shown.empty()) continue;
    std::stable_sort(shown.begin(), shown.end(),
                     [](const WaypointResult* a, const WaypointResult* b) { return (a->error_px <= 10) > (b->error_px <= 10); });
    std::vector<Image> images;
    std::vector<std::string> captions;
    for (const WaypointResult* r : shown) {
      const std::string stem = ExampleStem(row.name, r->index);
      const fs::path pose = dir / "examples" / (stem + "_pose.png");
      const fs::path energy = dir / "examples" / (stem + "_energy.png");
      const std::string verdict = r->error_px <= 10 ? "success" : "failure";
      images.push_back(io::ReadImage(pose.string()));
      captions.push_back("#" + std::to_string(r->index) + " " + verdict + " " + Num(r->error_px, 1) + " px");
      if (fs::exists(energy)) {
        images.push_back(io::ReadImage(energy.string()));
        captions.push_back("energy (yellow = low)");
      }
    }
    const int columns = images.size() > shown.size() ? 4 : 3;
    const std::string name = "figures/examples_" + row.name + ".png";
    io::WriteImage((dir / name).string(), report::Montage(images, captions, columns, 200));
    out.emplace_back(name, row.name + ": the first " + std::to_string(shown.size()) +
                               " waypoints, successes first: the map with the true tile (green) and the estimate "
                               "(red, the BEV drawn at it), and the energy over the map (Fig. 4).");
  }
  return out;
}

/// Each sweep as sweeps/NAME.csv and a figure; returns (figure, caption) of each.
std::vector<std::pair<std::string, std::string>> WriteSweeps(const fs::path& dir, const EvalResult& result) {
  std::vector<std::pair<std::string, std::string>> out;
  if (result.sweeps.empty()) return out;
  fs::create_directories(dir / "sweeps");
  fs::create_directories(dir / "figures");
  for (const Sweep& sweep : result.sweeps) {
    std::string csv = "setting,x,group,waypoints,mean error px,median error px,within 5 px,within 10 px,mean heading error deg,median s/query\n";
    for (const SweepPoint& p : sweep.points)
      csv += CsvCell(p.label) + "," + Num(p.x, 3) + "," + Num(p.group, 3) + "," + std::to_string(p.summary.waypoints) + "," +
             Num(p.summary.error_px.mean) + "," + Num(p.summary.error_px.median) + "," + Num(p.summary.within_5_px, 3) + "," +
             Num(p.summary.within_10_px, 3) + "," + Num(p.summary.error_deg.mean) + "," + Num(p.summary.median_seconds, 4) + "\n";
    WriteFileAtomic((dir / "sweeps" / (sweep.name + ".csv")).string(), csv);
    report::ChartOptions c;
    c.y_label = "mean position error, px";
    c.y_min = 0;
    std::vector<report::Series> series;
    const bool timed = sweep.name == "two-stage" || sweep.name == "cascade";
    if (timed) {
      c.title = sweep.name == "two-stage" ? "Two-stage search: error against time (Fig. 3)" : "Cascade: error against time over N";
      c.x_label = "median seconds per query";
      c.log_x = true;
      std::map<double, report::Series> by_group;
      for (const SweepPoint& p : sweep.points) {
        report::Series& g = by_group[p.group];
        g.label = sweep.group_label.empty() ? "N = 1, 3, 6, 12, 24" : sweep.group_label + " = " + Num(p.group, 0) + " deg, m = 1..8";
        g.x.push_back(std::max(1e-4, p.summary.median_seconds));
        g.y.push_back(p.summary.error_px.mean);
      }
      for (auto& [group, g] : by_group) series.push_back(g);
    } else {
      c.title = sweep.name == "map-size" ? "Error against map size" : "Error against compass error";
      c.x_label = sweep.x_label;
      report::Series mean{"mean", {}, {}}, median{"median", {}, {}};
      for (const SweepPoint& p : sweep.points) {
        mean.x.push_back(p.x), mean.y.push_back(p.summary.error_px.mean);
        median.x.push_back(p.x), median.y.push_back(p.summary.error_px.median);
      }
      series = {mean, median};
    }
    const std::string file = "figures/sweep_" + sweep.name + ".png";
    io::WriteImage((dir / file).string(), report::LineChart(series, c));
    out.emplace_back(file, c.title + ": " + sweep.method + " on the first " +
                               std::to_string(sweep.points.empty() ? 0 : sweep.points[0].summary.waypoints +
                                                                          sweep.points[0].summary.skipped) +
                               " waypoints (sweeps/" + sweep.name + ".csv)." +
                               (sweep.note.empty() ? "" : " Times: " + sweep.note + "."));
  }
  return out;
}


}  // namespace

std::string ExampleStem(const std::string& method, int index) {
  char b[16];
  std::snprintf(b, sizeof b, "_w%03d", index);
  return method + b;
}

std::string TableMarkdown(const EvalResult& r) {
  std::string s = "# ecml eval: Table I\n\n" + ProtocolSentence(r) + "\n\n| ";
  for (const auto& c : TableColumns()) s += c + " | ";
  s += "\n|";
  for (std::size_t i = 0; i < TableColumns().size(); ++i) s += " --- |";
  s += "\n";
  for (const auto& row : r.rows) {
    s += "| ";
    for (const auto& c : RowCells(row)) s += c + " | ";
    s += "\n";
  }
  s += "\n## Methods\n\n";
  for (const auto& row : r.rows) s += "- `" + row.name + "`: " + row.description + "\n";
  return s;
}

void WriteReport(const std::string& dir_name, const EvalResult& result, const EvalOptions& options) {
  const fs::path dir(dir_name);
  WriteFileAtomic((dir / "table.md").string(), TableMarkdown(result));
  std::string csv;
  for (std::size_t i = 0; i < TableColumns().size(); ++i) csv += (i ? "," : "") + CsvCell(TableColumns()[i]);
  csv += "\n";
  std::vector<std::vector<std::string>> cells;
  for (const auto& row : result.rows) {
    cells.push_back(RowCells(row));
    for (std::size_t i = 0; i < cells.back().size(); ++i) csv += (i ? "," : "") + CsvCell(cells.back()[i]);
    csv += "\n";
  }
  WriteFileAtomic((dir / "table.csv").string(), csv);
  const std::string speed = SpeedCsv(result);
  WriteFileAtomic((dir / "speed.csv").string(), speed);
  std::vector<std::vector<std::string>> speed_rows;
  std::string speed_md = "# ecml eval: time per query\n\n| method | search | median s/query | mean s/query | mean poses scored |\n| --- | --- | --- | --- | --- |\n";
  for (const auto& row : result.rows) {
    if (!row.ran) continue;
    speed_rows.push_back({row.name, row.description, Num(row.summary.median_seconds, 3), Num(row.summary.mean_seconds, 3),
                          Num(row.summary.mean_pairs, 0)});
    speed_md += "| " + speed_rows.back()[0] + " | " + speed_rows.back()[1] + " | " + speed_rows.back()[2] + " | " +
                speed_rows.back()[3] + " | " + speed_rows.back()[4] + " |\n";
  }
  speed_md += "\nThreads: " + std::to_string(options.threads) + ". Whole run: " + Num(result.seconds, 1) + " s.\n";
  WriteFileAtomic((dir / "speed.md").string(), speed_md);

  const auto figures = WriteFigures(dir, result);
  const auto montages = WriteMontages(dir, result, options.examples);
  const auto sweeps = WriteSweeps(dir, result);
  std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>ecml eval report</title>\n"
      "<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
      "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
      "th{background:#eee}td:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd}"
      "figure{margin:1.5em 0}</style></head>\n<body>\n<h1>ecml eval</h1>\n";
  html += "<p>" + HtmlEscape(ProtocolSentence(result)) + "</p>\n";
  html += "<h2>Table I</h2>\n" + HtmlTable(TableColumns(), cells);
  html += "<h2>Methods</h2>\n<ul>\n";
  for (const auto& row : result.rows) html += "<li><b>" + HtmlEscape(row.name) + "</b>: " + HtmlEscape(row.description) + "</li>\n";
  html += "</ul>\n<h2>Time per query</h2>\n" +
          HtmlTable({"method", "search", "median s/query", "mean s/query", "mean poses scored"}, speed_rows);
  html += "<p>Threads: " + std::to_string(options.threads) + ". Whole run: " + Num(result.seconds, 1) + " s.</p>\n";
  html += "<h2>Figures</h2>\n";
  for (const auto& [file, caption] : figures)
    html += "<figure><img src=\"" + HtmlEscape(file) + "\" alt=\"" + HtmlEscape(caption) + "\"><figcaption>" +
            HtmlEscape(caption) + "</figcaption></figure>\n";
  if (!sweeps.empty()) html += "<h2>Sweeps</h2>\n";
  for (const auto& [file, caption] : sweeps)
    html += "<figure><img src=\"" + HtmlEscape(file) + "\" alt=\"" + HtmlEscape(caption) + "\"><figcaption>" +
            HtmlEscape(caption) + " <a href=\"" + HtmlEscape("sweeps/" + fs::path(file).stem().string().substr(6) + ".csv") +
            "\">data</a></figcaption></figure>\n";
  html += "<h2>Examples</h2>\n";
  for (const auto& [file, caption] : montages)
    html += "<figure><img src=\"" + HtmlEscape(file) + "\" alt=\"" + HtmlEscape(caption) + "\"><figcaption>" +
            HtmlEscape(caption) + "</figcaption></figure>\n";
  html += "<h2>Data</h2>\n<ul>\n";
  for (const auto& s : result.sources) html += "<li>" + HtmlEscape(s) + "</li>\n";
  html += "</ul>\n<p>Command: <code>" + HtmlEscape(options.command_line) + "</code></p>\n";
  html += "<p>Files: <a href=\"table.md\">table.md</a>, <a href=\"table.csv\">table.csv</a>, "
          "<a href=\"speed.csv\">speed.csv</a>, per-waypoint results in runs/*.jsonl.</p>\n";
  // For headless checks: after load, the body says how many images there are and how many broke.
  html += "<script>window.addEventListener('load',function(){var n=document.images.length,b=0;"
          "for(var i=0;i<n;i++){var m=document.images[i];if(!(m.complete&&m.naturalWidth>0))b++;}"
          "document.body.setAttribute('data-images',n);document.body.setAttribute('data-broken-images',b);});"
          "</script>\n</body></html>\n";
  WriteFileAtomic((dir / "report.html").string(), html);
}

}  // namespace ecml::eval
