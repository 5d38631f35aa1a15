/// Seeded mutation of valid files: every reader either returns a cloud or throws ecml::Error.
#include <liblzf/lzf.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

std::string SeedPcdCompressed() {
  std::string raw;
  const std::vector<testing::TestPoint> pts = testing::RandomPoints(40, 71);
  for (int f = 0; f < 4; ++f)
    for (const testing::TestPoint& p : pts)
      testing::Put(&raw, static_cast<float>(f == 0 ? p.x : f == 1 ? p.y : f == 2 ? p.z : p.intensity));
  std::string packed(raw.size() * 2, '\0');
  const unsigned n = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), packed.data(),
                                  static_cast<unsigned>(packed.size()));
  std::string out =
      "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 40\nHEIGHT 1\n"
      "POINTS 40\nDATA binary_compressed\n";
  testing::Put(&out, static_cast<std::uint32_t>(n));
  testing::Put(&out, static_cast<std::uint32_t>(raw.size()));
  return out + packed.substr(0, n);
}

std::string SeedNpy() {
  std::string data;
  for (int i = 0; i < 40 * 8; ++i) testing::Put(&data, static_cast<float>(i));
  return testing::NpyFile(
      1, "{'descr': [('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('', '|V4'), ('intensity', '<f4'), ('ring', '<u2'), "
         "('', '|V10')], 'fortran_order': False, 'shape': (40,), }", data);
}

std::string SeedLas() {
  std::string h(375, '\0');
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[25] = 4;
  testing::Poke<std::uint16_t>(&h, 94, 375);
  std::string geo;
  for (std::uint16_t v : {1, 1, 0, 1, 3072, 0, 1, 2994}) testing::Put(&geo, v);
  std::string vlr(2, '\0');
  vlr += std::string("LASF_Projection") + '\0';
  testing::Put<std::uint16_t>(&vlr, 34735);
  testing::Put<std::uint16_t>(&vlr, static_cast<std::uint16_t>(geo.size()));
  vlr += std::string(32, '\0') + geo;
  testing::Poke<std::uint32_t>(&h, 96, static_cast<std::uint32_t>(375 + vlr.size()));
  testing::Poke<std::uint32_t>(&h, 100, 1);
  h[104] = 6;
  testing::Poke<std::uint16_t>(&h, 105, 30);
  for (int k = 0; k < 3; ++k) testing::Poke<double>(&h, 131 + 8 * static_cast<std::size_t>(k), 0.01);
  testing::Poke<std::uint64_t>(&h, 235, 375 + vlr.size() + 40 * 30);
  testing::Poke<std::uint64_t>(&h, 247, 40);
  std::string pts;
  for (int i = 0; i < 40 * 30; ++i) pts += static_cast<char>(i * 7);
  return h + vlr + pts;
}

TEST(Fuzz, MutatedFilesNeverCrashTheReaders) {
  testing::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> seeds = {
      {"a.pcd", SeedPcdCompressed()},
      {"b.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nPOINTS 3\nDATA ascii\n"
                "1 2 3\n4 5 6\nnan 1 2\n"},
      {"c.npy", SeedNpy()},
      {"d.las", SeedLas()},
      {"e.bin", std::string(160, '\x01')}};
  for (const auto& [name, seed] : seeds) {
    testing::WriteBytes(dir.file(name), seed);
    ASSERT_NO_THROW(ReadPointCloud(dir.file(name))) << name << " (the unmutated seed must read)";
  }
  // ECML_FUZZ_SEED_DIR=D also writes the seeds as the libFuzzer corpora D/<target>/ of fuzz/
  // (scripts/fuzz.sh): the corpora are generated here, not copied from elsewhere.
  if (const char* seed_dir = std::getenv("ECML_FUZZ_SEED_DIR")) {
    const std::map<std::string, std::string> target_of = {
        {".pcd", "pcd"}, {".npy", "npy"}, {".las", "las"}, {".bin", "kitti_bin"}};
    for (const auto& [name, seed] : seeds) {
      const std::filesystem::path folder = std::filesystem::path(seed_dir) / target_of.at(name.substr(name.size() - 4));
      std::filesystem::create_directories(folder);
      testing::WriteBytes((folder / name).string(), seed);
    }
  }
  // ECML_FUZZ_TRIALS=N runs N mutations per seed (default 400, a few seconds).
  const char* env = std::getenv("ECML_FUZZ_TRIALS");
  const int trials = env ? std::max(1, std::atoi(env)) : 400;
  std::mt19937 rng(77);
  int clouds = 0, errors = 0;
  for (const auto& [name, seed] : seeds) {
    for (int trial = 0; trial < trials; ++trial) {
      std::string bytes = seed;
      switch (trial % 3) {
        case 0: bytes.resize(rng() % bytes.size()); break;  // truncation
        case 1:
          for (int k = 0, n = 1 + static_cast<int>(rng() % 4); k < n; ++k)
            bytes[rng() % bytes.size()] = static_cast<char>(rng());
          break;
        default: {  // an extreme 32-bit value somewhere (sizes, counts, offsets)
          const std::uint32_t extremes[] = {0u, 1u, 0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu, 0xFFFFu};
          if (bytes.size() >= 4)
            testing::Poke(&bytes, rng() % (bytes.size() - 3), extremes[rng() % 6]);
        }
      }
      const std::string path = dir.file("m_" + name);
      testing::WriteBytes(path, bytes);
      try {
        const PointCloud c = ReadPointCloud(path);
        EXPECT_LE(c.size() + c.dropped_nonfinite, 1000u) << name << " trial " << trial;
        ++clouds;
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        ++errors;
      } catch (const std::exception& e) {
        ADD_FAILURE() << name << " trial " << trial << ": unexpected " << typeid(e).name() << ": " << e.what();
      }
    }
  }
  EXPECT_GT(errors, trials / 4);
  EXPECT_GT(clouds, trials / 40);
}

}  // namespace
}  // namespace ecml::io
