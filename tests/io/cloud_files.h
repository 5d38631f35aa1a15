#pragma once
/// Test-side encoders for the point-cloud formats (written independently of the readers), a
/// seeded random cloud with a few non-finite points, and the expected result of reading it.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/core/point_cloud.h"

namespace ecml::testing {

/// A point as the tests generate it (double precision; readers store floats).
struct TestPoint {
  double x, y, z, intensity;
};

/// `n` points in a 100 m box, intensities 0..255; every 17th point gets a NaN or Inf coordinate.
inline std::vector<TestPoint> RandomPoints(std::size_t n, unsigned seed, bool nonfinite = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> coord(-50.0, 50.0), inten(0.0, 255.0);
  std::vector<TestPoint> pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    pts[i] = {coord(rng), coord(rng), coord(rng) * 0.1, std::round(inten(rng))};
    if (nonfinite && i % 17 == 5) {
      const double bad = (i % 2) ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
      (i % 3 == 0 ? pts[i].x : i % 3 == 1 ? pts[i].y : pts[i].z) = bad;
    }
  }
  return pts;
}

inline bool Finite(const TestPoint& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

inline std::size_t CountNonFinite(const std::vector<TestPoint>& pts) {
  std::size_t n = 0;
  for (const TestPoint& p : pts) n += !Finite(p);
  return n;
}

/// Checks `cloud` holds exactly the finite points of `pts`, in order, within `tol`.
inline void ExpectCloud(const PointCloud& cloud, const std::vector<TestPoint>& pts, bool intensity,
                        double tol = 0.0) {
  std::vector<TestPoint> finite;
  for (const TestPoint& p : pts)
    if (Finite(p)) finite.push_back(p);
  ASSERT_EQ(cloud.size(), finite.size());
  EXPECT_EQ(cloud.dropped_nonfinite, pts.size() - finite.size());
  EXPECT_EQ(cloud.has_intensity, intensity);
  for (std::size_t i = 0; i < finite.size(); ++i) {
    const Point& q = cloud.points[i];
    ASSERT_NEAR(q.x, static_cast<float>(finite[i].x), tol) << "point " << i;
    ASSERT_NEAR(q.y, static_cast<float>(finite[i].y), tol) << "point " << i;
    ASSERT_NEAR(q.z, static_cast<float>(finite[i].z), tol) << "point " << i;
    if (intensity) {
      ASSERT_NEAR(q.intensity, static_cast<float>(finite[i].intensity), tol) << "point " << i;
    }
  }
}

inline void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Appends the little-endian bytes of `v`.
template <typename T>
void Put(std::string* out, T v) {
  char buf[sizeof(T)];
  std::memcpy(buf, &v, sizeof(T));
  out->append(buf, sizeof(T));
}

/// Overwrites the bytes at `offset` with `v`.
template <typename T>
void Poke(std::string* out, std::size_t offset, T v) {
  std::memcpy(out->data() + offset, &v, sizeof(T));
}

/// Appends `v` converted to a numeric type given by kind ('f', 'i', 'u') and size in bytes.
inline void PutTyped(std::string* out, char kind, int size, double v) {
  if (kind == 'f') {
    if (size == 4) Put(out, static_cast<float>(v));
    else Put(out, v);
    return;
  }
  const double r = std::isfinite(v) ? std::round(v) : 0.0;
  switch (size) {
    case 1: kind == 'i' ? Put(out, static_cast<std::int8_t>(r)) : Put(out, static_cast<std::uint8_t>(r)); break;
    case 2: kind == 'i' ? Put(out, static_cast<std::int16_t>(r)) : Put(out, static_cast<std::uint16_t>(r)); break;
    case 4: kind == 'i' ? Put(out, static_cast<std::int32_t>(r)) : Put(out, static_cast<std::uint32_t>(r)); break;
    default: kind == 'i' ? Put(out, static_cast<std::int64_t>(r)) : Put(out, static_cast<std::uint64_t>(r)); break;
  }
}

/// A .npy file: magic, version, padded header dict, data.
inline std::string NpyFile(int major, const std::string& dict, const std::string& data) {
  std::string header = dict;
  const std::size_t preamble = major == 1 ? 10 : 12;
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(major);
  out += '\0';
  if (major == 1) Put(&out, static_cast<std::uint16_t>(header.size()));
  else Put(&out, static_cast<std::uint32_t>(header.size()));
  return out + header + data;
}

/// Runs a shell command; returns its exit status.
inline int Run(const std::string& command) {
  const int rc = std::system(command.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// True when /usr/bin/python3 can import `module` (e.g. "numpy", "pandas").
inline bool PythonHas(const std::string& module) {
  return Run("/usr/bin/python3 -c 'import " + module + "' >/dev/null 2>&1") == 0;
}

/// Asserts that `expr` throws ecml::Error whose message contains every one of `parts`.
#define EXPECT_ERROR_WITH(expr, ...)                                                         \
  do {                                                                                       \
    try {                                                                                    \
      (void)(expr);                                                                          \
      ADD_FAILURE() << "expected ecml::Error from " #expr;                                   \
    } catch (const ::ecml::Error& e) {                                                       \
      for (const std::string& part : std::vector<std::string>{__VA_ARGS__})                  \
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos)                       \
            << "message '" << e.what() << "' lacks '" << part << "'";                        \
    }                                                                                        \
  } while (0)

}  // namespace ecml::testing
