/// ASPRS LAS 1.0-1.4, uncompressed, point data record formats 0-10. Every format starts with
/// int32 X, Y, Z and uint16 intensity; coordinates are X * scale + offset. The CRS comes from the
/// OGC WKT record (LASF_Projection 2112) or the GeoTIFF key directory (LASF_Projection 34735).
#include <cstring>
#include <string_view>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::io {
namespace {

constexpr std::size_t kMinHeaderBytes = 227;  // LAS 1.0-1.2 public header block
constexpr std::size_t kHeader14Bytes = 375;   // LAS 1.4
constexpr std::size_t kVlrHeaderBytes = 54;
constexpr std::size_t kEvlrHeaderBytes = 60;
constexpr std::uint16_t kGeoKeyDirectoryRecord = 34735;
constexpr std::uint16_t kOgcWktRecord = 2112;
constexpr std::uint16_t kProjectedCsTypeGeoKey = 3072;
constexpr std::uint16_t kGeographicTypeGeoKey = 2048;
/// Base record length of point formats 0..10 (a header may declare more: extra bytes).
constexpr std::uint16_t kRecordBytes[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

struct CrsRecords {
  std::string wkt;
  int epsg = 0;
};

std::string UserId(const std::uint8_t* p) {
  const char* s = reinterpret_cast<const char*>(p);
  return std::string(s, strnlen(s, 16));
}

[[noreturn]] void FailLaz(const std::string& path) {
  Fail("file ", path, ": is LAZ-compressed; convert it with laszip or pdal first (e.g. laszip -i in.laz -o out.las)");
}

/// EPSG code from a GeoKeyDirectory (uint16 array: version, revision, minor, key count, then
/// key id, tag location, count, value per key); 0 when none is stated.
int EpsgFromGeoKeys(const std::string& path, const std::uint8_t* p, std::uint64_t len) {
  if (len < 8) Fail("file ", path, ": LAS GeoKeyDirectory record is truncated");
  const std::uint16_t keys = detail::LoadLE<std::uint16_t>(p + 6);
  if ((std::uint64_t{keys} + 1) * 8 > len)
    Fail("file ", path, ": LAS GeoKeyDirectory promises ", keys, " keys but holds ", len / 8 - 1);
  int projected = 0, geographic = 0;
  for (std::uint16_t k = 0; k < keys; ++k) {
    const std::uint8_t* e = p + 8 + std::size_t{k} * 8;
    const std::uint16_t id = detail::LoadLE<std::uint16_t>(e);
    const std::uint16_t location = detail::LoadLE<std::uint16_t>(e + 2);
    const std::uint16_t value = detail::LoadLE<std::uint16_t>(e + 6);
    if (location != 0 || value == 0 || value == 32767) continue;  // not an inline, defined code
    if (id == kProjectedCsTypeGeoKey) projected = value;
    if (id == kGeographicTypeGeoKey) geographic = value;
  }
  return projected ? projected : geographic;
}

void ReadCrsRecord(const std::string& path, const std::string& user, std::uint16_t record, const std::uint8_t* p,
                   std::uint64_t len, CrsRecords* crs) {
  if (user == "laszip encoded") FailLaz(path);
  if (user != "LASF_Projection") return;
  if (record == kOgcWktRecord) {
    crs->wkt.assign(reinterpret_cast<const char*>(p), len);
    crs->wkt.resize(strnlen(crs->wkt.c_str(), crs->wkt.size()));
  } else if (record == kGeoKeyDirectoryRecord) {
    crs->epsg = EpsgFromGeoKeys(path, p, len);
  }
}

}  // namespace

PointCloud ReadLas(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  const std::uint64_t file_size = bytes.size();
  const std::uint8_t* b = bytes.data();
  if (file_size < 4 || std::memcmp(b, "LASF", 4) != 0) Fail("file ", path, ": wrong magic: not a LAS file");
  if (file_size < kMinHeaderBytes)
    Fail("file ", path, ": truncated LAS header (", file_size, " bytes, need ", kMinHeaderBytes, ")");
  const int major = b[24], minor = b[25];
  if (major != 1 || minor > 4) Fail("file ", path, ": LAS version ", major, ".", minor, " is not supported (1.0-1.4)");
  const std::uint16_t header_size = detail::LoadLE<std::uint16_t>(b + 94);
  const std::uint32_t point_offset = detail::LoadLE<std::uint32_t>(b + 96);
  const std::uint32_t vlr_count = detail::LoadLE<std::uint32_t>(b + 100);
  const std::uint8_t format_byte = b[104];
  const std::uint16_t record_bytes = detail::LoadLE<std::uint16_t>(b + 105);
  if (header_size < kMinHeaderBytes || header_size > file_size)
    Fail("file ", path, ": LAS header size ", header_size, " is invalid for a file of ", file_size, " bytes");
  if (point_offset < header_size || point_offset > file_size)
    Fail("file ", path, ": LAS offset to point data ", point_offset, " lies outside the file (", file_size, " bytes)");
  if ((format_byte & 0xC0) != 0) FailLaz(path);
  const int format = format_byte;
  if (format > 10) Fail("file ", path, ": LAS point format ", format, " is not supported (0-10)");
  if (record_bytes < kRecordBytes[format])
    Fail("file ", path, ": LAS point record length ", record_bytes, " is shorter than format ", format, "'s ",
         kRecordBytes[format], " bytes");
  std::uint64_t count = detail::LoadLE<std::uint32_t>(b + 107);
  const bool has_14_header = minor >= 4 && header_size >= kHeader14Bytes;
  if (has_14_header) {
    const std::uint64_t count64 = detail::LoadLE<std::uint64_t>(b + 247);
    if (count64 != 0) count = count64;
  }
  if (count > limits.points())
    Fail("file ", path, ": LAS header states an absurd point count ", count, detail::OverTheLimit(limits.points()));
  double scale[3], offset[3];
  for (int k = 0; k < 3; ++k) {
    scale[k] = detail::LoadLE<double>(b + 131 + 8 * k);
    offset[k] = detail::LoadLE<double>(b + 155 + 8 * k);
    if (!std::isfinite(scale[k]) || scale[k] == 0.0 || !std::isfinite(offset[k]))
      Fail("file ", path, ": LAS header has an invalid scale or offset");
  }

  CrsRecords crs;
  std::uint64_t pos = header_size;
  for (std::uint32_t v = 0; v < vlr_count; ++v) {
    if (kVlrHeaderBytes > file_size - pos)
      Fail("file ", path, ": LAS header promises ", vlr_count, " VLRs but VLR ", v, " is truncated");
    const std::uint8_t* h = b + pos;
    const std::uint16_t record = detail::LoadLE<std::uint16_t>(h + 18);
    const std::uint64_t len = detail::LoadLE<std::uint16_t>(h + 20);
    pos += kVlrHeaderBytes;
    if (len > file_size - pos) Fail("file ", path, ": LAS VLR ", v, " (", len, " bytes) runs past the end of the file");
    ReadCrsRecord(path, UserId(h + 2), record, b + pos, len, &crs);
    pos += len;
  }
  if (has_14_header) {
    const std::uint64_t evlr_start = detail::LoadLE<std::uint64_t>(b + 235);
    const std::uint32_t evlr_count = detail::LoadLE<std::uint32_t>(b + 243);
    if (evlr_count > 0 && evlr_start > file_size)
      Fail("file ", path, ": LAS extended VLRs start at ", evlr_start, ", past the end of the file");
    pos = evlr_start;
    for (std::uint32_t v = 0; v < evlr_count; ++v) {
      if (kEvlrHeaderBytes > file_size - pos)
        Fail("file ", path, ": LAS header promises ", evlr_count, " extended VLRs but EVLR ", v, " is truncated");
      const std::uint8_t* h = b + pos;
      const std::uint16_t record = detail::LoadLE<std::uint16_t>(h + 18);
      const std::uint64_t len = detail::LoadLE<std::uint64_t>(h + 20);
      pos += kEvlrHeaderBytes;
      if (len > file_size - pos)
        Fail("file ", path, ": LAS extended VLR ", v, " (", len, " bytes) runs past the end of the file");
      ReadCrsRecord(path, UserId(h + 2), record, b + pos, len, &crs);
      pos += len;
    }
  }

  const std::uint64_t need = count * record_bytes;
  const std::uint64_t have = file_size - point_offset;
  if (have < need)
    Fail("file ", path, ": LAS header promises ", count, " points (", need, " bytes) but the file holds ", have,
         " bytes of point data (", have / record_bytes, " points): truncated");
  detail::CloudBuilder builder(count, /*has_intensity=*/true);
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint8_t* p = b + point_offset + i * record_bytes;
    builder.Add(detail::LoadLE<std::int32_t>(p) * scale[0] + offset[0],
                detail::LoadLE<std::int32_t>(p + 4) * scale[1] + offset[1],
                detail::LoadLE<std::int32_t>(p + 8) * scale[2] + offset[2], detail::LoadLE<std::uint16_t>(p + 12));
  }
  PointCloud cloud = builder.Take();
  // LAS 1.4 formats 6-10 (or the global-encoding WKT bit) make the WKT record authoritative;
  // older files state their CRS in GeoTIFF keys and may carry an informal WKT beside them.
  const bool wkt_first = format >= 6 || (detail::LoadLE<std::uint16_t>(b + 6) & 0x10) != 0;
  if (!crs.wkt.empty() && (wkt_first || crs.epsg == 0)) cloud.crs_wkt = crs.wkt;
  else if (crs.epsg != 0) cloud.crs_wkt = "EPSG:" + std::to_string(crs.epsg);
  return cloud;
}

}  // namespace ecml::io
