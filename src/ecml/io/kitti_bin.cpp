/// KITTI Velodyne .bin: a headerless array of float32 (x, y, z, reflectance) records.
#include <cstring>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::io {

namespace {
constexpr std::size_t kRecordBytes = 4 * sizeof(float);
}  // namespace

PointCloud ReadKittiBin(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  if (bytes.size() % kRecordBytes != 0)
    Fail("file ", path, ": size ", bytes.size(), " bytes is not a multiple of 16 (float32 x, y, z, reflectance)",
         ": truncated or not a KITTI .bin");
  const std::size_t n = bytes.size() / kRecordBytes;
  if (n > limits.points()) Fail("file ", path, ": absurd size (", n, " points)", detail::OverTheLimit(limits.points()));
  detail::CloudBuilder builder(n, /*has_intensity=*/true);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = bytes.data() + i * kRecordBytes;
    builder.Add(detail::LoadLE<float>(p), detail::LoadLE<float>(p + 4), detail::LoadLE<float>(p + 8),
                detail::LoadLE<float>(p + 12));
  }
  return builder.Take();
}

void WriteKittiBin(const std::string& path, const PointCloud& cloud) {
  std::vector<float> data;
  data.reserve(cloud.size() * 4);
  for (const Point& p : cloud) {
    data.push_back(p.x);
    data.push_back(p.y);
    data.push_back(p.z);
    data.push_back(cloud.has_intensity ? p.intensity : 0.0f);
  }
  detail::WriteFileAtomically(path, data.data(), data.size() * sizeof(float));
}

}  // namespace ecml::io
