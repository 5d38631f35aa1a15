#include "ecml/io/manifest.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ecml/core/error.h"

namespace ecml::io {
namespace {
namespace fs = std::filesystem;

/// Comma-separated cells, each stripped of blanks and quotes.
std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r\""), e = cell.find_last_not_of(" \t\r\"");
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

std::vector<ManifestEntry> ReadManifest(const std::string& path) {
  std::ifstream in(path);
  if (!in) Fail("manifest ", path, ": cannot open it");
  std::string line;
  if (!std::getline(in, line)) Fail("manifest ", path, ": empty (expected a header map,scan,heading_deg)");
  const std::vector<std::string> header = SplitCells(line);
  const auto column = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int c_map = column("map"), c_scan = column("scan"), c_heading = column("heading_deg");
  if (c_map < 0 || c_scan < 0 || c_heading < 0)
    Fail("manifest ", path, ": the header must name the columns map, scan and heading_deg, got '", line, "'");
  const fs::path base = fs::path(path).parent_path();
  const auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (base / p).string(); };
  std::vector<ManifestEntry> entries;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = SplitCells(line);
    if (cells.size() != header.size())
      Fail("manifest ", path, " line ", number, ": ", cells.size(), " columns, the header has ", header.size());
    ManifestEntry e;
    e.line = number;
    const std::string& map = cells[static_cast<std::size_t>(c_map)];
    const std::string& scan = cells[static_cast<std::size_t>(c_scan)];
    if (map.empty() || scan.empty()) Fail("manifest ", path, " line ", number, ": empty map or scan");
    e.map = resolve(map);
    e.scan = resolve(scan);
    const std::string& h = cells[static_cast<std::size_t>(c_heading)];
    if (!h.empty()) {
      char* end = nullptr;
      const double v = std::strtod(h.c_str(), &end);
      if (end == h.c_str() || *end != '\0')
        Fail("manifest ", path, " line ", number, ": heading_deg '", h, "' is not a number");
      if (!std::isfinite(v) || std::abs(v) > 360.0)
        Fail("manifest ", path, " line ", number, ": heading_deg must be within ±360 degrees, got ", v);
      e.heading_deg = v;
    }
    entries.push_back(std::move(e));
  }
  if (entries.empty()) Fail("manifest ", path, ": no frames");
  return entries;
}

}  // namespace ecml::io
