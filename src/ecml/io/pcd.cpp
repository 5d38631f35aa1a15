/// PCD v0.7 (Point Cloud Library): a text header, then ascii, binary (row-major) or
/// binary_compressed (LZF, column-major: all values of field 0, then field 1, ...) data.
#include <liblzf/lzf.h>

#include <algorithm>
#include <charconv>
#include <limits>
#include <cstring>
#include <optional>
#include <sstream>
#include <string_view>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::io {
namespace {

constexpr std::size_t kMaxHeaderBytes = 1 << 20;
constexpr std::uint64_t kMaxPointBytes = 1 << 24;

struct PcdField {
  std::string name;
  int size = 4;     ///< bytes per value: 1, 2, 4 or 8
  char type = 'F';  ///< I (signed), U (unsigned), F (float)
  std::uint64_t count = 1;
  std::uint64_t offset = 0;  ///< byte offset inside a row-major record
  std::uint64_t column = 0;  ///< index of the first value in an ascii line
};

enum class PcdData { kAscii, kBinary, kCompressed };

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t points = 0;
  std::uint64_t point_bytes = 0;
  std::uint64_t values_per_point = 0;
  PcdData data = PcdData::kAscii;
  std::size_t data_start = 0;  ///< first byte after the DATA line
};

std::vector<std::string> Tokens(std::string_view line) {
  std::vector<std::string> out;
  std::istringstream in{std::string(line)};
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

std::uint64_t ParseCount(const std::string& path, const std::string& key, const std::string& text) {
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size())
    Fail("file ", path, ": PCD header ", key, " value '", text, "' is not a non-negative integer");
  return v;
}

PcdHeader ParseHeader(const std::string& path, const std::vector<std::uint8_t>& bytes, std::uint64_t max_points) {
  PcdHeader h;
  std::vector<std::string> names, sizes, types, counts;
  std::optional<std::uint64_t> width, height, points;
  bool any_key = false, have_data = false;
  std::size_t pos = 0;
  const std::size_t limit = std::min(bytes.size(), kMaxHeaderBytes);
  while (pos < limit && !have_data) {
    std::size_t end = pos;
    while (end < bytes.size() && bytes[end] != '\n') ++end;
    std::string_view line(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    pos = end < bytes.size() ? end + 1 : end;
    if (line.size() > 65536) Fail("file ", path, ": not a PCD file (header line longer than 64 KiB)");
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string> tok = Tokens(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string key = detail::Lower(tok[0]);
    const std::vector<std::string> args(tok.begin() + 1, tok.end());
    if (!any_key && key != "version" && key != "fields")
      Fail("file ", path, ": wrong magic: not a PCD file (expected a VERSION or FIELDS header line)");
    any_key = true;
    if (key == "version") {
    } else if (key == "fields") {
      names = args;
    } else if (key == "size") {
      sizes = args;
    } else if (key == "type") {
      types = args;
    } else if (key == "count") {
      counts = args;
    } else if (key == "width" && args.size() == 1) {
      width = ParseCount(path, "WIDTH", args[0]);
    } else if (key == "height" && args.size() == 1) {
      height = ParseCount(path, "HEIGHT", args[0]);
    } else if (key == "points" && args.size() == 1) {
      points = ParseCount(path, "POINTS", args[0]);
    } else if (key == "viewpoint") {
    } else if (key == "data" && args.size() == 1) {
      const std::string mode = detail::Lower(args[0]);
      if (mode == "ascii") h.data = PcdData::kAscii;
      else if (mode == "binary") h.data = PcdData::kBinary;
      else if (mode == "binary_compressed") h.data = PcdData::kCompressed;
      else Fail("file ", path, ": PCD DATA mode '", args[0], "' is not ascii, binary or binary_compressed");
      have_data = true;
    } else {
      Fail("file ", path, ": malformed PCD header line '", std::string(line), "'");
    }
  }
  if (!have_data) Fail("file ", path, ": PCD header has no DATA line (truncated or not a PCD file)");
  h.data_start = pos;
  if (names.empty()) Fail("file ", path, ": PCD header has no FIELDS");
  if (sizes.size() != names.size() || types.size() != names.size())
    Fail("file ", path, ": PCD header has ", names.size(), " FIELDS but ", sizes.size(), " SIZE and ",
         types.size(), " TYPE entries");
  if (!counts.empty() && counts.size() != names.size())
    Fail("file ", path, ": PCD header has ", names.size(), " FIELDS but ", counts.size(), " COUNT entries");
  for (std::size_t f = 0; f < names.size(); ++f) {
    PcdField field;
    field.name = names[f];
    const std::uint64_t size = ParseCount(path, "SIZE", sizes[f]);
    if (size != 1 && size != 2 && size != 4 && size != 8)
      Fail("file ", path, ": PCD field '", field.name, "' has SIZE ", size, " (expected 1, 2, 4 or 8)");
    field.size = static_cast<int>(size);
    const std::string type = types[f];
    if (type.size() != 1 || (type[0] != 'I' && type[0] != 'U' && type[0] != 'F'))
      Fail("file ", path, ": PCD field '", field.name, "' has TYPE '", type, "' (expected I, U or F)");
    field.type = type[0];
    if (field.type == 'F' && field.size != 4 && field.size != 8)
      Fail("file ", path, ": PCD field '", field.name, "' is a float of ", field.size, " bytes");
    field.count = counts.empty() ? 1 : ParseCount(path, "COUNT", counts[f]);
    if (field.count == 0 || field.count > kMaxPointBytes)
      Fail("file ", path, ": PCD field '", field.name, "' has absurd COUNT ", field.count);
    field.offset = h.point_bytes;
    field.column = h.values_per_point;
    h.point_bytes += size * field.count;
    h.values_per_point += field.count;
    if (h.point_bytes > kMaxPointBytes) Fail("file ", path, ": PCD point record of absurd size");
    h.fields.push_back(field);
  }
  if (!width) Fail("file ", path, ": PCD header has no WIDTH");
  const std::uint64_t rows = height.value_or(1);
  std::uint64_t wh = 0;
  if (!detail::MulOk(*width, rows, &wh) || wh > max_points)
    Fail("file ", path, ": PCD header WIDTH x HEIGHT = ", *width, " x ", rows, " is absurd",
         detail::OverTheLimit(max_points));
  h.points = points.value_or(wh);
  if (h.points != wh)
    Fail("file ", path, ": PCD header POINTS ", h.points, " differs from WIDTH x HEIGHT = ", wh);
  return h;
}

const PcdField* FindField(const PcdHeader& h, std::initializer_list<const char*> names) {
  for (const char* name : names)
    for (const PcdField& f : h.fields)
      if (detail::Lower(f.name) == name) return &f;
  return nullptr;
}

double LoadValue(const std::uint8_t* p, const PcdField& f) {
  switch (f.type) {
    case 'F':
      return f.size == 4 ? static_cast<double>(detail::LoadLE<float>(p)) : detail::LoadLE<double>(p);
    case 'I':
      switch (f.size) {
        case 1: return detail::LoadLE<std::int8_t>(p);
        case 2: return detail::LoadLE<std::int16_t>(p);
        case 4: return detail::LoadLE<std::int32_t>(p);
        default: return static_cast<double>(detail::LoadLE<std::int64_t>(p));
      }
    default:
      switch (f.size) {
        case 1: return detail::LoadLE<std::uint8_t>(p);
        case 2: return detail::LoadLE<std::uint16_t>(p);
        case 4: return detail::LoadLE<std::uint32_t>(p);
        default: return static_cast<double>(detail::LoadLE<std::uint64_t>(p));
      }
  }
}

struct XyziFields {
  const PcdField *x, *y, *z, *i;
};

XyziFields RequireXyz(const std::string& path, const PcdHeader& h) {
  XyziFields f{FindField(h, {"x"}), FindField(h, {"y"}), FindField(h, {"z"}),
               FindField(h, {"intensity", "reflectance", "i"})};
  if (!f.x || !f.y || !f.z) Fail("file ", path, ": PCD file lacks one of the required fields x, y, z");
  return f;
}

PointCloud ReadAscii(const std::string& path, const std::vector<std::uint8_t>& bytes, const PcdHeader& h,
                     const XyziFields& f) {
  // Each point needs at least one character and one separator per value.
  const std::uint64_t have = bytes.size() - h.data_start;
  if (h.points > 0 && have + 1 < h.points * 2 * h.values_per_point)
    Fail("file ", path, ": PCD header promises ", h.points, " points but the ", have,
         " bytes of ascii data cannot hold them (truncated)");
  detail::CloudBuilder builder(h.points, f.i != nullptr);
  std::vector<double> values(h.values_per_point);
  std::uint64_t lines = 0;
  std::size_t pos = h.data_start, line_no = 0;
  while (pos < bytes.size()) {
    std::size_t end = pos;
    while (end < bytes.size() && bytes[end] != '\n') ++end;
    const char* p = reinterpret_cast<const char*>(bytes.data()) + pos;
    const char* const line_end = reinterpret_cast<const char*>(bytes.data()) + end;
    pos = end < bytes.size() ? end + 1 : end;
    ++line_no;
    std::size_t n = 0;
    while (true) {
      while (p < line_end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p >= line_end) break;
      if (n == values.size())
        Fail("file ", path, ": PCD ascii data line ", line_no, " has more than ", values.size(), " values");
      if (*p == '+') ++p;
      double v = 0;
      const auto [next, ec] = std::from_chars(p, line_end, v);
      if (ec == std::errc::result_out_of_range) {
        v = std::numeric_limits<double>::infinity();
      } else if (ec != std::errc() || (next < line_end && *next != ' ' && *next != '\t' && *next != '\r')) {
        Fail("file ", path, ": PCD ascii data line ", line_no, " has a value that is not a number");
      }
      values[n++] = v;
      p = next;
      while (p < line_end && *p != ' ' && *p != '\t' && *p != '\r') ++p;
    }
    if (n == 0) continue;
    if (n != values.size())
      Fail("file ", path, ": PCD ascii data line ", line_no, " has ", n, " values, expected ", values.size());
    if (++lines > h.points)
      Fail("file ", path, ": PCD ascii data holds more than the ", h.points, " points its header promises");
    builder.Add(values[f.x->column], values[f.y->column], values[f.z->column], f.i ? values[f.i->column] : 0.0);
  }
  if (lines < h.points)
    Fail("file ", path, ": PCD header promises ", h.points, " points but the file holds ", lines, " (truncated)");
  return builder.Take();
}

PointCloud ReadBinary(const std::string& path, const std::vector<std::uint8_t>& bytes, const PcdHeader& h,
                      const XyziFields& f) {
  const std::uint64_t need = h.points * h.point_bytes;  // both bounded: no overflow
  const std::uint64_t have = bytes.size() - h.data_start;
  if (have < need)
    Fail("file ", path, ": PCD header promises ", h.points, " points (", need, " bytes) but the file holds ", have,
         " bytes of data (", have / h.point_bytes, " points): truncated");
  detail::CloudBuilder builder(h.points, f.i != nullptr);
  const std::uint8_t* data = bytes.data() + h.data_start;
  for (std::uint64_t i = 0; i < h.points; ++i) {
    const std::uint8_t* rec = data + i * h.point_bytes;
    builder.Add(LoadValue(rec + f.x->offset, *f.x), LoadValue(rec + f.y->offset, *f.y),
                LoadValue(rec + f.z->offset, *f.z), f.i ? LoadValue(rec + f.i->offset, *f.i) : 0.0);
  }
  return builder.Take();
}

PointCloud ReadCompressed(const std::string& path, const std::vector<std::uint8_t>& bytes, const PcdHeader& h,
                          const XyziFields& f) {
  const std::uint64_t have = bytes.size() - h.data_start;
  if (have < 8) Fail("file ", path, ": PCD binary_compressed data is truncated (no size words)");
  const std::uint8_t* sizes = bytes.data() + h.data_start;
  const std::uint32_t compressed = detail::LoadLE<std::uint32_t>(sizes);
  const std::uint32_t uncompressed = detail::LoadLE<std::uint32_t>(sizes + 4);
  const std::uint64_t need = h.points * h.point_bytes;
  if (compressed > have - 8)
    Fail("file ", path, ": PCD compressed block of ", compressed, " bytes but the file holds ", have - 8,
         " (truncated)");
  if (uncompressed != need)
    Fail("file ", path, ": PCD header promises ", h.points, " points (", need,
         " bytes) but the compressed block unpacks to ", uncompressed, " bytes");
  // LZF expands at most ~90x; a larger claim is a corrupt header, not a reason to allocate.
  if (need > std::uint64_t{compressed} * 100 + 64)
    Fail("file ", path, ": PCD compressed block of ", compressed, " bytes cannot hold ", need, " bytes");
  std::vector<std::uint8_t> raw(need);
  if (need > 0) {
    const unsigned int got = lzf_decompress(sizes + 8, compressed, raw.data(), uncompressed);
    if (got != uncompressed)
      Fail("file ", path, ": PCD binary_compressed data is corrupt (LZF decompression failed)");
  }
  // Column-major: field k occupies points * size_k * count_k bytes starting at points * offset_k.
  auto at = [&](const PcdField& fl, std::uint64_t i) {
    return LoadValue(raw.data() + h.points * fl.offset + i * fl.size * fl.count, fl);
  };
  detail::CloudBuilder builder(h.points, f.i != nullptr);
  for (std::uint64_t i = 0; i < h.points; ++i)
    builder.Add(at(*f.x, i), at(*f.y, i), at(*f.z, i), f.i ? at(*f.i, i) : 0.0);
  return builder.Take();
}

}  // namespace

PointCloud ReadPcd(const std::string& path, const ReadLimits& limits) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  const PcdHeader header = ParseHeader(path, bytes, limits.points());
  const XyziFields fields = RequireXyz(path, header);
  switch (header.data) {
    case PcdData::kAscii: return ReadAscii(path, bytes, header, fields);
    case PcdData::kBinary: return ReadBinary(path, bytes, header, fields);
    default: return ReadCompressed(path, bytes, header, fields);
  }
}

}  // namespace ecml::io
