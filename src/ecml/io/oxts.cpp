/// KITTI OXTS text records (raw devkit dataformat.txt): 25 doubles then 5 integers.
#include "ecml/io/oxts.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"

namespace ecml::io {
namespace {

constexpr int kFields = 30;
constexpr int kDoubles = 25;

/// The record's 25 double fields, in file order.
std::vector<double*> Doubles(OxtsRecord& r) {
  return {&r.lat, &r.lon, &r.alt, &r.roll, &r.pitch, &r.yaw, &r.vn, &r.ve, &r.vf, &r.vl, &r.vu, &r.ax, &r.ay,
          &r.az, &r.af, &r.al, &r.au, &r.wx, &r.wy, &r.wz, &r.wf, &r.wl, &r.wu, &r.pos_accuracy, &r.vel_accuracy};
}
std::vector<int*> Ints(OxtsRecord& r) { return {&r.navstat, &r.numsats, &r.posmode, &r.velmode, &r.orimode}; }

}  // namespace

OxtsRecord ParseOxts(const std::string& line, const std::string& source) {
  std::vector<double> values;
  const char* p = line.c_str();
  while (true) {
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
    if (*p == '\0') break;
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || (*end != '\0' && *end != ' ' && *end != '\t' && *end != '\r' && *end != '\n'))
      Fail("file ", source, ": OXTS value ", values.size() + 1, " is not a number");
    values.push_back(v);
    p = end;
  }
  if (values.size() != kFields)
    Fail("file ", source, ": OXTS record has ", values.size(), " values, expected ", kFields);
  OxtsRecord r;
  const std::vector<double*> doubles = Doubles(r);
  for (int k = 0; k < kDoubles; ++k) *doubles[static_cast<std::size_t>(k)] = values[static_cast<std::size_t>(k)];
  const std::vector<int*> ints = Ints(r);
  for (std::size_t k = 0; k < ints.size(); ++k) {
    const double v = values[kDoubles + k];
    if (!(std::fabs(v) < 1e9) || v != std::floor(v))
      Fail("file ", source, ": OXTS value ", kDoubles + k + 1, " (", v, ") must be an integer");
    *ints[k] = static_cast<int>(v);
  }
  return r;
}

OxtsRecord ReadOxts(const std::string& path) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  std::string text(bytes.begin(), bytes.end());
  if (text.find('\0') != std::string::npos) Fail("file ", path, ": OXTS record is not text");
  // One record: the first non-empty line; anything after it is an error.
  const std::size_t first = text.find_first_not_of(" \t\r\n");
  const std::size_t eol = text.find('\n', first);
  if (eol != std::string::npos && text.find_first_not_of(" \t\r\n", eol) != std::string::npos)
    Fail("file ", path, ": OXTS file holds more than one line");
  return ParseOxts(text, path);
}

std::string FormatOxts(const OxtsRecord& record) {
  OxtsRecord r = record;
  std::string out;
  char buf[64];
  for (double* v : Doubles(r)) {
    // Shortest text that reads back to the same double: the round trip is exact.
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, *v);
    ECML_CHECK(ec == std::errc(), "to_chars failed");
    if (!out.empty()) out += ' ';
    out.append(buf, end);
  }
  for (int* v : Ints(r)) out += ' ' + std::to_string(*v);
  return out;
}

void WriteOxts(const std::string& path, const OxtsRecord& record) {
  const std::string line = FormatOxts(record) + "\n";
  detail::WriteFileAtomically(path, line.data(), line.size());
}

}  // namespace ecml::io
