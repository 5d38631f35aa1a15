#include "ecml/io/ecml_route.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ecml/core/error.h"

namespace ecml::io {
namespace {

namespace fs = std::filesystem;

/// Every non-empty line of `path` as numbers: "[a, b, c]" (brackets and commas optional).
std::vector<std::vector<double>> ReadNumberRows(const fs::path& path, std::size_t columns) {
  std::ifstream in(path);
  if (!in) Fail("cannot open ", path.string());
  std::vector<std::vector<double>> rows;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    std::replace_if(line.begin(), line.end(), [](char c) { return c == '[' || c == ']' || c == ','; }, ' ');
    std::istringstream fields(line);
    std::vector<double> row;
    for (std::string field; fields >> field;) {
      char* end = nullptr;
      const double v = std::strtod(field.c_str(), &end);
      if (end == field.c_str() || *end != '\0' || !std::isfinite(v))
        Fail(path.string(), " line ", number, ": '", field, "' is not a finite number");
      row.push_back(v);
    }
    if (row.empty()) continue;
    if (row.size() != columns)
      Fail(path.string(), " line ", number, ": expected ", columns, " numbers, got ", row.size());
    rows.push_back(std::move(row));
  }
  return rows;
}

/// The one file of `dir` whose name ends in `suffix`.
fs::path FindOne(const fs::path& dir, const std::string& suffix) {
  std::vector<fs::path> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      found.push_back(e.path());
  }
  if (found.size() != 1)
    Fail("ECML route ", dir.string(), ": expected one *", suffix, " file, found ", found.size());
  return found.front();
}

}  // namespace

bool IsEcmlRoute(const std::string& dir) {
  return fs::is_directory(fs::path(dir) / "lidar_data") && fs::is_regular_file(fs::path(dir) / "sat_images/pixel_gps.txt");
}

EcmlRoute ReadEcmlRoute(const std::string& dir) {
  const fs::path root(dir);
  if (!IsEcmlRoute(dir)) Fail("ECML route ", dir, ": no lidar_data/ and sat_images/pixel_gps.txt in it");
  EcmlRoute route;
  route.root = dir;
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(root / "lidar_data"))
    if (e.path().extension() == ".npy") scans.push_back(e.path());
  std::sort(scans.begin(), scans.end());
  if (scans.empty()) Fail("ECML route ", dir, ": no .npy scans in lidar_data/");
  const auto gps = ReadNumberRows(FindOne(root, "_gps_synced.txt"), 3);
  const auto odom = ReadNumberRows(FindOne(root, "_odom_synced.txt"), 5);
  const auto pixels = ReadNumberRows(root / "sat_images/pixel_gps.txt", 2);
  for (const auto& [name, n] : {std::pair<const char*, std::size_t>{"_gps_synced.txt", gps.size()},
                                {"_odom_synced.txt", odom.size()}, {"sat_images/pixel_gps.txt", pixels.size()}})
    if (n != scans.size())
      Fail("ECML route ", dir, ": ", name, " has ", n, " records for ", scans.size(), " scans in lidar_data/");
  const fs::path maps = root / "sat_images/processed_maps64";
  route.map_path = FindOne(maps, ".png").string();
  for (std::size_t i = 0; i < scans.size(); ++i) {
    EcmlRouteFrame f;
    f.scan_path = scans[i].string();
    f.lat = gps[i][1];
    f.lon = gps[i][2];
    if (std::abs(f.lat) > 85 || std::abs(f.lon) > 180)
      Fail("ECML route ", dir, ": GPS record ", i + 1, " (", f.lat, ", ", f.lon, ") is not a latitude and longitude");
    f.utm_e = odom[i][1];
    f.utm_n = odom[i][2];
    const double qz = odom[i][3], qw = odom[i][4];
    if (std::hypot(qz, qw) < 1e-6) Fail("ECML route ", dir, ": odometry record ", i + 1, " has no rotation (qz = qw = 0)");
    f.heading_grid_rad = 2.0 * std::atan2(qz, qw);
    f.label_x = pixels[i][0];
    f.label_y = pixels[i][1];
    route.frames.push_back(std::move(f));
  }
  return route;
}

}  // namespace ecml::io
