/// Format detection (magic bytes first, then the extension) and the one ReadPointCloud entry.
#include "ecml/io/point_cloud_reader.h"

#include <cstring>
#include <filesystem>
#include <fstream>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"

namespace ecml::io {
namespace {

/// Up to the first 512 bytes of `path`; throws when it cannot be read or is empty.
std::string FileStart(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail("file ", path, ": does not exist");
  if (std::filesystem::is_directory(path, ec)) Fail("file ", path, ": is a directory, not a point cloud");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail("file ", path, ": cannot be opened for reading");
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.empty()) Fail("file ", path, ": is empty");
  return head;
}

/// A PCD file starts with comment lines and then VERSION (or FIELDS).
bool LooksLikePcd(const std::string& head) {
  std::size_t pos = 0;
  while (pos < head.size()) {
    while (pos < head.size() && (head[pos] == ' ' || head[pos] == '\t' || head[pos] == '\r' || head[pos] == '\n'))
      ++pos;
    if (pos < head.size() && head[pos] == '#') {
      pos = head.find('\n', pos);
      if (pos == std::string::npos) return false;
      continue;
    }
    return head.compare(pos, 7, "VERSION") == 0 || head.compare(pos, 6, "FIELDS") == 0;
  }
  return false;
}

}  // namespace

CloudFormat DetectCloudFormat(const std::string& path) {
  const std::string ext = detail::Lower(std::filesystem::path(path).extension().string());
  const std::string head = FileStart(path);
  if (head.compare(0, 4, "LASF") == 0) {
    if (ext == ".laz" || (head.size() > 104 && (static_cast<unsigned char>(head[104]) & 0xC0) != 0))
      Fail("file ", path, ": is LAZ-compressed; convert it with laszip or pdal first (e.g. laszip -i in.laz -o out.las)");
    return CloudFormat::kLas;
  }
  if (head.compare(0, 6, "\x93NUMPY") == 0) return CloudFormat::kNpy;
  if (LooksLikePcd(head)) return CloudFormat::kPcd;
  if (ext == ".laz")
    Fail("file ", path, ": is LAZ-compressed; convert it with laszip or pdal first (e.g. laszip -i in.laz -o out.las)");
  if (ext == ".bin") return CloudFormat::kKittiBin;
  if (ext == ".pcd") return CloudFormat::kPcd;
  if (ext == ".npy") return CloudFormat::kNpy;
  if (ext == ".las") return CloudFormat::kLas;
  Fail("file ", path, ": unknown point-cloud format (no LAS/NumPy/PCD magic, and the extension '", ext,
       "' is not .bin, .pcd, .npy or .las)");
}

PointCloud ReadPointCloud(const std::string& path, const ReadLimits& limits) {
  switch (DetectCloudFormat(path)) {
    case CloudFormat::kKittiBin: return ReadKittiBin(path, limits);
    case CloudFormat::kPcd: return ReadPcd(path, limits);
    case CloudFormat::kNpy: return ReadNpy(path, limits);
    case CloudFormat::kLas: return ReadLas(path, limits);
  }
  Fail("file ", path, ": unknown point-cloud format");
}

}  // namespace ecml::io
