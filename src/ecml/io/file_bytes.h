#pragma once
/// Internal helpers shared by the readers and writers of this folder (not a public interface):
/// whole-file reads with clear errors, atomic writes, bounds-checked little-endian loads and a
/// cloud builder that drops non-finite points.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "ecml/core/point_cloud.h"

namespace ecml::io::detail {

/// The tail of a message refusing more points than `max_points` (ReadLimits).
inline std::string OverTheLimit(std::uint64_t max_points) {
  return " (more than the reader's limit of " + std::to_string(max_points) + " points, ReadLimits::max_points)";
}

/// The bytes of `path`; throws ecml::Error when it is missing, unreadable or empty.
std::vector<std::uint8_t> ReadFileBytes(const std::string& path);

/// Writes `size` bytes to `path` through a temporary file in the same folder and a rename, so
/// readers never see a half-written file.
void WriteFileAtomically(const std::string& path, const void* data, std::size_t size);

/// Loads a little-endian T at `p` (the caller has checked the bounds).
template <typename T>
T LoadLE(const std::uint8_t* p) {
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "ecml assumes a little-endian host");
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

/// a * b, or false when it overflows 64 bits.
inline bool MulOk(std::uint64_t a, std::uint64_t b, std::uint64_t* out) {
  return !__builtin_mul_overflow(a, b, out);
}

/// Converts to a finite float; false for NaN, Inf or a value outside float's range.
inline bool ToFloat(float v, float* out) {
  *out = v;
  return std::isfinite(v);
}
template <typename T, std::enable_if_t<std::is_integral_v<T>, int> = 0>
bool ToFloat(T v, float* out) {
  *out = static_cast<float>(v);
  return true;
}
inline bool ToFloat(double v, float* out) {
  if (!std::isfinite(v) || std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max())) return false;
  *out = static_cast<float>(v);
  return true;
}

/// Collects points, dropping (and counting) those with a non-finite coordinate. A non-finite
/// intensity is stored as 0.
class CloudBuilder {
 public:
  CloudBuilder(std::size_t expected, bool has_intensity);
  template <typename X, typename Y, typename Z, typename I>
  void Add(X x, Y y, Z z, I intensity) {
    float fx, fy, fz, fi;
    if (!ToFloat(x, &fx) || !ToFloat(y, &fy) || !ToFloat(z, &fz)) {
      ++cloud_.dropped_nonfinite;
      return;
    }
    cloud_.points.push_back(Point{fx, fy, fz, ToFloat(intensity, &fi) ? fi : 0.0f});
  }
  PointCloud Take() { return std::move(cloud_); }

 private:
  PointCloud cloud_;
};

/// Lower-case copy of an ASCII string.
std::string Lower(std::string s);

}  // namespace ecml::io::detail
