/// `ecml track` end to end with the shipped models: a procedural drive simulated by `ecml
/// simulate` (a seed no model trained on), tracked through a corrupt scan, a kidnapping (the scans
/// jump 15 frames ahead while the odometry drives on) and an unknown heading.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "testing.h"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

using ::ecml::testing::Slurp;

std::string Binary() { return std::string(ECML_BINARY_DIR) + "/ecml"; }

struct TrackRun {
  int rc = -1;
  std::vector<json> frames;
  std::string err;
};

class TrackCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<ecml::testing::TempDir>();
    const std::string cmd = Binary() + " simulate --world procedural:suburb --seed 512 --map-size-m 360 --frames 50 " +
                            "--quiet --out " + dir_->file("world") + " > " + dir_->file("simulate.log") + " 2>&1";
    simulated_ = std::system(cmd.c_str()) == 0;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  void SetUp() override {
    if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built";
    ASSERT_TRUE(simulated_) << Slurp(dir_->file("simulate.log"));
  }
  static std::string Drive() { return dir_->file("world/drive_0000"); }
  static std::string Map() { return dir_->file("world/map.tif"); }

  /// A copy of the drive with only frames `keep`, in that order, timed as consecutive frames.
  static std::string Splice(const std::string& name, const std::vector<int>& keep) {
    const fs::path src(Drive()), dst(dir_->file(name));
    for (const char* sub : {"velodyne_points/data", "oxts/data"}) fs::create_directories(dst / sub);
    std::vector<std::string> stamps;
    std::istringstream in(Slurp((src / "velodyne_points/timestamps.txt").string()));
    for (std::string line; std::getline(in, line);) stamps.push_back(line);
    std::string times;
    for (std::size_t k = 0; k < keep.size(); ++k) {
      char from[24], to[24];
      std::snprintf(from, sizeof from, "%010d", keep[k]);
      std::snprintf(to, sizeof to, "%010zu", k);
      fs::copy_file(src / "velodyne_points/data" / (std::string(from) + ".bin"),
                    dst / "velodyne_points/data" / (std::string(to) + ".bin"));
      fs::copy_file(src / "oxts/data" / (std::string(from) + ".txt"), dst / "oxts/data" / (std::string(to) + ".txt"));
      times += stamps.at(k) + "\n";
    }
    for (const char* sub : {"velodyne_points", "oxts"}) std::ofstream(dst / sub / "timestamps.txt") << times;
    return dst.string();
  }

  static TrackRun Track(const std::string& args) {
    const std::string out = dir_->file("track.out"), err = dir_->file("track.err");
    const std::string cmd = Binary() + " track --no-progress --threads 1 " + args + " > " + out + " 2> " + err;
    TrackRun r;
    const int status = std::system(cmd.c_str());
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::istringstream in(Slurp(out));
    for (std::string line; std::getline(in, line);) r.frames.push_back(json::parse(line));
    r.err = Slurp(err);
    return r;
  }

  static std::unique_ptr<ecml::testing::TempDir> dir_;
  static bool simulated_;
};

std::unique_ptr<ecml::testing::TempDir> TrackCli::dir_;
bool TrackCli::simulated_ = false;

TEST_F(TrackCli, ConvergesThroughACorruptScanAndWritesTheTrack) {
  const std::string drive = Splice("corrupt", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19});
  std::ofstream(drive + "/velodyne_points/data/0000000010.bin", std::ios::trunc) << "broken";  // not 16-byte points
  const std::string out = dir_->file("out");
  const TrackRun r = Track("--drive " + drive + " --map " + Map() + " --out " + out);
  ASSERT_EQ(r.rc, 0) << r.err;
  ASSERT_EQ(r.frames.size(), 20u);
  EXPECT_NE(r.err.find("0000000010.bin skipped"), std::string::npos) << r.err;
  const json& skipped = r.frames[10];
  EXPECT_TRUE(skipped.contains("skipped"));
  EXPECT_FALSE(skipped["belief"]["measured"].get<bool>());
  EXPECT_FALSE(skipped["reliable"].get<bool>());
  for (std::size_t i = 3; i < r.frames.size(); ++i) {
    const json& f = r.frames[i];
    for (const char* field : {"x_px", "y_px", "easting", "northing", "lat", "lon", "heading_deg", "confidence",
                              "covariance_m2", "hypotheses", "reliable", "reasons", "error_m", "belief"})
      EXPECT_TRUE(f.contains(field)) << "frame " << i << " has no " << field;
    EXPECT_LT(f["error_m"].get<double>(), 6.0) << "frame " << i;
    EXPECT_TRUE(f["belief"]["converged"].get<bool>()) << "frame " << i;
  }
  EXPECT_TRUE(r.frames.back()["reliable"].get<bool>()) << r.frames.back().dump();
  // The files: the same lines, a GeoJSON track and its truth, a picture on the map's working grid.
  std::istringstream lines(Slurp(out + "/track.jsonl"));
  std::size_t n = 0;
  for (std::string line; std::getline(lines, line);) EXPECT_EQ(json::parse(line), r.frames.at(n++));
  EXPECT_EQ(n, r.frames.size());
  const json geo = json::parse(Slurp(out + "/track.geojson"));
  EXPECT_EQ(geo["type"], "FeatureCollection");
  std::vector<std::string> names;
  for (const json& f : geo["features"])
    if (f["geometry"]["type"] == "LineString") names.push_back(f["properties"]["name"]);
  EXPECT_EQ(names, (std::vector<std::string>{"track", "truth"}));
  EXPECT_GT(fs::file_size(out + "/track.png"), 1000u);
}

TEST_F(TrackCli, RecoversFromAKidnapping) {
  std::vector<int> keep;
  for (int i = 0; i < 12; ++i) keep.push_back(i);
  for (int i = 30; i < 50; ++i) keep.push_back(i);  // the scans jump 18 frames ahead
  const TrackRun r = Track("--drive " + Splice("kidnap", keep) + " --map " + Map());
  ASSERT_EQ(r.rc, 0) << r.err;
  ASSERT_EQ(r.frames.size(), keep.size());
  EXPECT_LT(r.frames[11]["error_m"].get<double>(), 6.0);
  bool reseeded = false;
  int recovered = -1;
  for (std::size_t i = 12; i < r.frames.size(); ++i) {
    reseeded = reseeded || r.frames[i]["belief"]["reseeded"].get<bool>();
    if (recovered < 0 && reseeded && r.frames[i]["error_m"].get<double>() < 6.0) recovered = static_cast<int>(i);
  }
  EXPECT_TRUE(reseeded);
  ASSERT_GE(recovered, 0);
  EXPECT_LE(recovered - 12, 20) << "relocalised " << recovered - 12 << " frames after the kidnapping";
  for (std::size_t i = recovered; i < r.frames.size(); ++i)
    EXPECT_LT(r.frames[i]["error_m"].get<double>(), 6.0) << "frame " << i;
}

TEST_F(TrackCli, TheHeadingUnknownConverges) {
  const TrackRun r = Track("--drive " + Drive() + " --map " + Map() + " --heading-unknown --max-frames 10");
  ASSERT_EQ(r.rc, 0) << r.err;
  ASSERT_EQ(r.frames.size(), 10u);
  EXPECT_TRUE(r.frames[0]["belief"]["global_search"].get<bool>());
  for (std::size_t i = 5; i < r.frames.size(); ++i) {
    EXPECT_LT(r.frames[i]["error_m"].get<double>(), 6.0) << "frame " << i;
    EXPECT_LT(r.frames[i]["heading_error_deg"].get<double>(), 5.0) << "frame " << i;
  }
}

TEST_F(TrackCli, BadInputIsNamed) {
  TrackRun r = Track("--drive " + Drive() + " --map " + Map() + " --start-frame 500");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("--start-frame 500"), std::string::npos) << r.err;
  r = Track("--drive " + Drive() + " --map " + Map() + " --particles 3");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("--particles"), std::string::npos) << r.err;
  r = Track("--drive " + Drive() + " --map " + Map() + " --model " + std::string(ECML_SOURCE_DIR) + "/models/ecml-ct.ecml");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("dense"), std::string::npos) << r.err;
}

TEST_F(TrackCli, BenchReportsTheColdStartAndTheConvergedFrame) {
  const std::string out = dir_->file("bench.out");
  const std::string cmd = Binary() + " bench --track --track-map-px 192 --track-frames 8 --threads 1 --json --drive " +
                          Drive() + " --map " + Map() + " > " + out + " 2> " + dir_->file("bench.err");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(dir_->file("bench.err"));
  const json j = json::parse(Slurp(out));
  ASSERT_EQ(j["track"].size(), 2u);  // the simulated 192-px suburb, and the drive given
  for (const json& row : j["track"]) {
    EXPECT_GT(row["cold_start_s"].get<double>(), 0.0) << row.dump();
    EXPECT_GT(row["converged_frames"].get<int>(), 0) << row.dump();
    EXPECT_GT(row["converged_s_per_frame"].get<double>(), 0.0) << row.dump();
    EXPECT_LT(row["median_error_m"].get<double>(), 6.0) << row.dump();
  }
  EXPECT_EQ(j["track"][0]["map_px"], 192);
}

}  // namespace
