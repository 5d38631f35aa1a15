/// KITTI raw drive folders: reading (scan list, timestamps, OXTS) and streaming writing.
#include "ecml/io/kitti_drive.h"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <sstream>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::io {
namespace {

namespace fs = std::filesystem;
constexpr std::int64_t kNsPerSecond = 1000000000;

/// Regular files in `folder` ending in `ext`, sorted by name; throws when the folder is missing.
std::vector<fs::path> ListFiles(const fs::path& folder, const std::string& ext) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) Fail("folder ", folder.string(), ": does not exist");
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(folder, ec))
    if (e.is_regular_file(ec) && e.path().extension() == ext) files.push_back(e.path());
  if (ec) Fail("folder ", folder.string(), ": cannot be listed: ", ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::int64_t> ReadTimestamps(const fs::path& path) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path.string());
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  std::vector<std::int64_t> stamps;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    stamps.push_back(ParseKittiTimestamp(line, path.string() + " line " + std::to_string(line_no)));
  }
  return stamps;
}

std::string FrameName(std::size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%010zu", index);
  return buf;
}

std::int64_t FloorDiv(std::int64_t a, std::int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); }

}  // namespace

std::int64_t ParseKittiTimestamp(const std::string& text, const std::string& source) {
  const std::size_t begin = text.find_first_not_of(" \t\r\n");
  const std::size_t last = text.find_last_not_of(" \t\r\n");
  const std::string t = begin == std::string::npos ? std::string() : text.substr(begin, last - begin + 1);
  auto bad = [&]() {
    Fail("file ", source, ": timestamp '", t, "' is not \"YYYY-MM-DD HH:MM:SS.fffffffff\"");
  };
  // Fixed layout: 0123-56-89 12:45:78[.fraction]
  if (t.size() < 19 || t[4] != '-' || t[7] != '-' || t[10] != ' ' || t[13] != ':' || t[16] != ':') bad();
  auto digits = [&](std::size_t at, std::size_t n) {
    int v = 0;
    for (std::size_t k = at; k < at + n; ++k) {
      if (t[k] < '0' || t[k] > '9') bad();
      v = v * 10 + (t[k] - '0');
    }
    return v;
  };
  std::tm tm{};
  tm.tm_year = digits(0, 4) - 1900;
  tm.tm_mon = digits(5, 2) - 1;
  tm.tm_mday = digits(8, 2);
  tm.tm_hour = digits(11, 2);
  tm.tm_min = digits(14, 2);
  tm.tm_sec = digits(17, 2);
  // Years past 2261 overflow int64 nanoseconds; no drive was recorded before 1900.
  if (tm.tm_year < 0 || tm.tm_year > 2200 - 1900) bad();
  if (tm.tm_mon < 0 || tm.tm_mon > 11 || tm.tm_mday < 1 || tm.tm_mday > 31 || tm.tm_hour > 23 || tm.tm_min > 59 ||
      tm.tm_sec > 60)
    bad();
  std::int64_t frac_ns = 0;
  if (t.size() > 19) {
    if (t[19] != '.' || t.size() == 20 || t.size() > 29) bad();
    const std::size_t n = t.size() - 20;
    frac_ns = digits(20, n);
    for (std::size_t k = n; k < 9; ++k) frac_ns *= 10;
  }
  const std::time_t seconds = timegm(&tm);
  return static_cast<std::int64_t>(seconds) * kNsPerSecond + frac_ns;
}

std::string FormatKittiTimestamp(std::int64_t ns) {
  const std::int64_t seconds = FloorDiv(ns, kNsPerSecond);
  const std::int64_t frac = ns - seconds * kNsPerSecond;
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02d %02d:%02d:%02d.%09lld", tm.tm_year + 1900, tm.tm_mon + 1,
                tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<long long>(frac));
  return buf;
}

KittiDrive ReadKittiDrive(const std::string& dir) {
  const fs::path root(dir);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) Fail("folder ", dir, ": KITTI drive folder does not exist");
  const std::vector<fs::path> scans = ListFiles(root / "velodyne_points" / "data", ".bin");
  const std::vector<fs::path> oxts = ListFiles(root / "oxts" / "data", ".txt");
  const fs::path stamps_path = root / "velodyne_points" / "timestamps.txt";
  const std::vector<std::int64_t> stamps = ReadTimestamps(stamps_path);
  if (scans.empty()) Fail("folder ", dir, ": KITTI drive has no scans in velodyne_points/data");
  if (scans.size() != stamps.size())
    Fail("folder ", dir, ": KITTI drive has ", scans.size(), " scans in velodyne_points/data but ", stamps.size(),
         " timestamps in velodyne_points/timestamps.txt");
  if (scans.size() != oxts.size())
    Fail("folder ", dir, ": KITTI drive has ", scans.size(), " scans in velodyne_points/data but ", oxts.size(),
         " OXTS records in oxts/data");
  KittiDrive drive;
  drive.root = dir;
  drive.frames.reserve(scans.size());
  for (std::size_t i = 0; i < scans.size(); ++i) {
    if (scans[i].stem() != oxts[i].stem())
      Fail("folder ", dir, ": KITTI drive frame ", i, " pairs scan ", scans[i].filename().string(),
           " with OXTS record ", oxts[i].filename().string(), " (names differ)");
    KittiFrame frame;
    frame.scan_path = scans[i].string();
    frame.oxts = ReadOxts(oxts[i].string());
    frame.timestamp_ns = stamps[i];
    drive.frames.push_back(std::move(frame));
  }
  return drive;
}

KittiDriveWriter::KittiDriveWriter(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  for (const char* sub : {"velodyne_points/data", "oxts/data"}) {
    fs::create_directories(fs::path(dir_) / sub, ec);
    if (ec) Fail("folder ", dir_, ": cannot create ", sub, ": ", ec.message());
  }
}

void KittiDriveWriter::Add(const PointCloud& cloud, const OxtsRecord& oxts, std::int64_t timestamp_ns) {
  const std::string name = FrameName(stamps_.size());
  WriteKittiBin((fs::path(dir_) / "velodyne_points" / "data" / (name + ".bin")).string(), cloud);
  WriteOxts((fs::path(dir_) / "oxts" / "data" / (name + ".txt")).string(), oxts);
  stamps_.push_back(timestamp_ns);
}

void KittiDriveWriter::Finish() {
  std::string text;
  for (std::int64_t ns : stamps_) text += FormatKittiTimestamp(ns) + "\n";
  for (const char* sub : {"velodyne_points", "oxts"})
    detail::WriteFileAtomically((fs::path(dir_) / sub / "timestamps.txt").string(), text.data(), text.size());
}

}  // namespace ecml::io
