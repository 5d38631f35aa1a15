/// Protocols as data: the shipped protocol file loads and is honest (gaps, roles), dishonest
/// files are refused with the entry named, places are cropped physically and prepared once, and
/// a whole protocol runs end to end on a small raster world into a table with a row per fold and
/// the worst fold.
#include "ecml/protocol/protocol_spec.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "ecml/geo/raster_crop.h"
#include "ecml/protocol/cross_validation.h"
#include "ecml/protocol/places.h"
#include "ecml/sim/raster_world.h"
#include "sim/sim_worlds.h"
#include "testing.h"

namespace ecml::protocol {
namespace {
namespace fs = std::filesystem;
using ::ecml::testing::ErrorOf;

using ::ecml::testing::Slurp;

TEST(BoxGap, MatchesTheNearestPointsOfTwoBoxes) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0, 100);
  for (int t = 0; t < 200; ++t) {
    std::array<double, 4> a{u(rng), u(rng), 0, 0}, b{u(rng), u(rng), 0, 0};
    a[2] = a[0] + u(rng) / 4, a[3] = a[1] + u(rng) / 4, b[2] = b[0] + u(rng) / 4, b[3] = b[1] + u(rng) / 4;
    double brute = 1e9;  // sampled edges of both boxes
    for (int i = 0; i <= 40; ++i)
      for (int j = 0; j <= 40; ++j) {
        const double ax = a[0] + (a[2] - a[0]) * i / 40, ay = a[1] + (a[3] - a[1]) * j / 40;
        const double bx = std::clamp(ax, b[0], b[2]), by = std::clamp(ay, b[1], b[3]);
        brute = std::min(brute, std::hypot(ax - bx, ay - by));
      }
    EXPECT_NEAR(BoxGapM(a, b), brute, 1.5) << t;
    EXPECT_LE(BoxGapM(a, b), brute + 1e-9);
  }
}

TEST(ProtocolSpec, TheLandUseProtocolHoldsEveryTestPlaceBehindItsGap) {
  const ProtocolSpec s = LoadProtocol(std::string(ECML_SOURCE_DIR) + "/configs/protocols/landuse-folds.yaml", "/shared");
  EXPECT_EQ(s.name, "landuse-folds");
  EXPECT_EQ(s.rasters.at("autzen-west"), "/shared/data/autzen-west");
  EXPECT_EQ(s.place("ecml-route").route, "/shared/fixtures/ecml-sample/2_2024-02-15-14-03-43_0");
  int raster_folds = 0, tests = 0;
  for (const Fold& f : s.folds) {
    tests += f.role == FoldRole::kTest;
    const Place& test = s.place(f.test);
    if (test.kind != PlaceKind::kRasterCrop) continue;
    ++raster_folds;
    EXPECT_EQ(s.sensors.at(test.sensor).beams, 64) << f.name << ": test scans come from the test sensor";
    for (const std::string& t : f.train) {
      const Place& train = s.place(t);
      if (train.kind == PlaceKind::kRasterCrop) {
        EXPECT_GE(BoxGapM(test.box_m, train.box_m), 200) << f.name << " " << t;
      }
      if (train.kind != PlaceKind::kRoute) {
        EXPECT_EQ(s.sensors.at(train.sensor).beams, 32) << t;
      }
    }
  }
  EXPECT_GE(raster_folds, 3);
  EXPECT_GE(tests, 1);
  EXPECT_EQ(s.fold("fields").role, FoldRole::kTest);
  EXPECT_EQ(s.fold("stadium").role, FoldRole::kValidation);
  // Adaptation drives cover the test band with the training sensor and other routes.
  for (const char* name : {"stadium", "fields", "river"}) {
    const Fold& f = s.fold(name);
    ASSERT_EQ(f.adapt.size(), 1u) << name;
    const Place& adapt = s.place(f.adapt[0]), &test = s.place(f.test);
    EXPECT_EQ(adapt.box_m, test.box_m) << name;
    EXPECT_EQ(s.sensors.at(adapt.sensor).beams, 32) << name;
    EXPECT_NE(adapt.seed, test.seed) << name;
  }
}

class ProtocolFileTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& places, const std::string& folds) {
    const std::string path = dir_.file("p.yaml");
    std::ofstream(path) << "name: t\ndata_dir: " << dir_.file("data") << "\nrasters: {r: " << dir_.file("r")
                        << "}\nsensors:\n  s: {beams: 8}\nplaces:\n" << places << "folds:\n" << folds;
    return path;
  }
  testing::TempDir dir_;
};

TEST_F(ProtocolFileTest, RefusesATrainingCropNearerThanTheGap) {
  const std::string path = Write(
      "  a: {raster: r, box_m: [0, 0, 100, 100], sensor: s, seed: 1, drives: 1, frames: 2}\n"
      "  b: {raster: r, box_m: [0, 250, 100, 400], sensor: s, seed: 1, drives: 1, frames: 2}\n",
      "  - {name: f, role: test, test: a, train: [b]}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }),
            path + ": fold f: training place b lies 150 m from test place a (min_gap_m is 200)");
}

TEST_F(ProtocolFileTest, AdaptationPlacesMayCoverTheTestAreaButNeverWithItsDrives) {
  const std::string places =
      "  a: {raster: r, box_m: [0, 0, 100, 100], sensor: s, seed: 1, drives: 1, frames: 2}\n"
      "  b: {raster: r, box_m: [0, 0, 100, 100], sensor: s, seed: 2, drives: 1, frames: 2}\n";
  std::string path = Write(places, "  - {name: f, role: test, test: a, adapt: [b]}\n");
  EXPECT_EQ(LoadProtocol(path, "").fold("f").adapt, std::vector<std::string>{"b"});
  path = Write(places, "  - {name: f, role: test, test: a, adapt: [a]}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": fold f: adapts on its own test place a");
  path = Write(places + "  c: {raster: r, box_m: [0, 0, 50, 50], sensor: s, seed: 1, drives: 1, frames: 2}\n",
               "  - {name: f, role: test, test: a, adapt: [c]}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }),
            path + ": fold f: adaptation place c has the test place's seed and sensor: the same drives as the test");
  path = Write(places, "  - {name: f, role: test, test: a, adapt: [z]}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": fold f: adaptation place 'z' is not in 'places'");
}

TEST_F(ProtocolFileTest, RefusesUnknownKeysRolesPlacesAndItsOwnTestPlace) {
  const std::string a = "  a: {raster: r, box_m: [0, 0, 100, 100], sensor: s, seed: 1, drives: 1, frames: 2}\n";
  std::string path = Write(a, "  - {name: f, role: test, test: a, train: [a]}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": fold f: trains on its own test place a");
  path = Write(a, "  - {name: f, role: tset, test: a}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": folds[0]: role must be validation or test, got tset");
  path = Write(a, "  - {name: f, role: test, test: z}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": fold f: test place 'z' is not in 'places'");
  path = Write("  a: {raster: r, box_m: [0, 0, 100, 100], sensor: s, seed: 1, drives: 1, frames: 2, fog: 1}\n",
               "  - {name: f, role: test, test: a}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": places.a: unknown key 'fog'");
  path = Write("  a: {raster: r, box_m: [0, 100, 100, 0], sensor: s, seed: 1, drives: 1, frames: 2}\n",
               "  - {name: f, role: test, test: a}\n");
  EXPECT_NE(ErrorOf([&] { LoadProtocol(path, ""); }).find("places.a: box_m"), std::string::npos);
  path = Write("  a: {procedural: suburb, sensor: nope, seed: 1, drives: 1, frames: 2}\n", "  - {name: f, role: test, test: a}\n");
  EXPECT_EQ(ErrorOf([&] { LoadProtocol(path, ""); }), path + ": place a: sensor 'nope' is not in 'sensors'");
  EXPECT_NE(ErrorOf([&] { LoadProtocol(dir_.file("missing.yaml"), ""); }).find("missing.yaml: cannot be read"),
            std::string::npos);
}

/// A 300 m x 600 m raster world (buildings, so that the scans have points) as GeoTIFFs.
class PreparedPlacesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::World w = sim::testing::FlatWorld(600, 1200);
    for (double n = 4879420; n < 4879990; n += 60)
      for (double e = 490030; e < 490280; e += 70) sim::testing::AddBox(w, e, n, e + 12, n + 9, 6);
    sim::WriteWorldRasters(w, dir_.file("r"), "ortho.tif");
    std::ofstream(dir_.file("p.yaml"))
        << "name: small\ndata_dir: " << dir_.file("data") << "\nrasters: {r: " << dir_.file("r") << "}\n"
        << "evaluation: {waypoints: 4, map_px: 64, heading_noise_deg: 5, seed: 2}\n"
        << "sensors:\n  test: {beams: 16, azimuth_step_deg: 1.0, spacing_m: 5}\n"
        << "places:\n"
        << "  north: {raster: r, box_m: [0, 0, 300, 200], sensor: test, seed: 3, drives: 2, frames: 12}\n"
        << "  south: {raster: r, box_m: [0, 400, 300, 600], sensor: test, seed: 3, drives: 2, frames: 12}\n"
        << "folds:\n"
        << "  - {name: n, role: validation, land_use: north part, test: north, train: [south]}\n"
        << "  - {name: s, role: test, land_use: south part, test: south, train: [north]}\n";
    spec_ = LoadProtocol(dir_.file("p.yaml"), "");
  }
  testing::TempDir dir_;
  ProtocolSpec spec_;
};

TEST_F(PreparedPlacesTest, CropsPhysicallyPreparesOnceAndChecksTheWrittenGap) {
  const auto sources = PreparePlace(spec_, "north", false);
  ASSERT_EQ(sources.size(), 2u);  // its two drives
  const geo::RasterExtent whole = geo::ReadRasterExtent(dir_.file("r/ortho.tif"));
  const geo::RasterExtent crop = geo::ReadRasterExtent(dir_.file("data/north-world/ortho.tif"));
  EXPECT_EQ(crop.width, 600);
  EXPECT_EQ(crop.height, 400);  // 200 m of 0.5 m cells: nothing south of it is in the file
  EXPECT_DOUBLE_EQ(crop.north, whole.north);
  for (const char* f : {"dsm.tif", "dtm.tif", "intensity.tif"})
    EXPECT_EQ(geo::ReadRasterExtent(dir_.file(std::string("data/north-world/") + f)).height, 400) << f;
  const auto stamp = fs::last_write_time(dir_.file("data/north/place.json"));
  PreparePlace(spec_, "north", false);  // prepared: reused as it is
  EXPECT_EQ(fs::last_write_time(dir_.file("data/north/place.json")), stamp);
  PreparePlace(spec_, "south", false);
  EXPECT_NEAR(CheckWrittenGap(spec_, spec_.fold("n")), 200.0, 1e-6);
  // Settings that differ from the prepared folder's: prepared again.
  spec_.places["north"].frames = 5;
  PreparePlace(spec_, "north", false);
  EXPECT_NE(Slurp(dir_.file("data/north/place.json")).find("\"frames\": 5"), std::string::npos);
}

TEST_F(PreparedPlacesTest, RunsEveryFoldIntoOneTableWithTheWorstFold) {
  ProtocolRunOptions o;
  o.eval.methods = {"canny", "random"};
  o.eval.protocol.tile_px = 32;
  o.eval.method.tile_px = 32;
  o.eval.progress = false;
  o.eval.examples = 0;
  o.report_dir = dir_.file("report");
  const ProtocolResult r = RunProtocol(spec_, o);
  ASSERT_EQ(r.folds.size(), 2u);
  EXPECT_EQ(r.folds[0].held_out, "gap 200 m");
  for (const auto& f : r.folds) {
    EXPECT_TRUE(fs::exists(dir_.file("report/" + f.fold.name + "/report.html")));
    ASSERT_EQ(f.result.rows.size(), 2u);
    EXPECT_GT(f.result.rows[1].summary.waypoints, 0);
  }
  const FoldResult* worst = WorstFold(spec_, r, "random", {FoldRole::kValidation, FoldRole::kTest});
  ASSERT_NE(worst, nullptr);
  for (const auto& f : r.folds)
    EXPECT_GE(worst->result.rows[1].summary.error_px.mean, f.result.rows[1].summary.error_px.mean);
  const std::string table = Slurp(dir_.file("report/table.md"));
  EXPECT_NE(table.find("## Worst fold"), std::string::npos);
  EXPECT_NE(table.find("| n | validation | gap 200 m | canny |"), std::string::npos) << table;
  EXPECT_NE(table.find("| s | test | gap 200 m | random |"), std::string::npos) << table;
  // The lost detection of the method with a posterior, calibrated on the validation fold.
  EXPECT_NE(table.find("## Lost detection"), std::string::npos) << table;
  EXPECT_NE(table.find("### canny\n\nCalibrated: confidence < "), std::string::npos) << table;
  EXPECT_EQ(table.find("### random"), std::string::npos) << table;
  const std::string csv = Slurp(dir_.file("report/table.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 2 folds x 2 methods
  EXPECT_NE(Slurp(dir_.file("report/report.html")).find("href=\"s/report.html\""), std::string::npos);
  // A fold model for a method that does not run is refused before anything runs.
  o.fold_models["s"]["siamese"] = "x.ecml";
  EXPECT_NE(ErrorOf([&] { RunProtocol(spec_, o); }).find("'siamese' is not among `methods`"), std::string::npos);
  o.fold_models.clear();
  o.folds = {"nope"};
  EXPECT_NE(ErrorOf([&] { RunProtocol(spec_, o); }).find("no fold named nope (folds: n, s)"), std::string::npos);
}

TEST_F(PreparedPlacesTest, TracksAFoldsDrivesBesideTheOneShot) {
  ProtocolRunOptions o;
  o.eval.methods = {"random"};
  o.eval.progress = false;
  o.eval.examples = 0;
  o.eval.threads = 1;
  o.folds = {"n"};
  o.tracked_drives = 1;  // the shipped default pair tracks the first drive of the fold's test place
  o.report_dir = dir_.file("report");
  const ProtocolResult r = RunProtocol(spec_, o);
  ASSERT_EQ(r.folds.size(), 1u);
  ASSERT_TRUE(r.folds[0].tracked.has_value());
  const TrackedFold& t = *r.folds[0].tracked;
  EXPECT_EQ(t.drives, 1u);
  EXPECT_EQ(t.tracked_px.size(), 2u);  // frames 10 and 11 of the 12
  EXPECT_EQ(t.one_shot_px.size(), 2u);
  EXPECT_EQ(t.wrong + t.good, 2u);
  const std::string table = Slurp(dir_.file("report/table.md"));
  EXPECT_NE(table.find("## Tracked along drives"), std::string::npos) << table;
  EXPECT_NE(table.find("| n | validation | 1 | 2 | "), std::string::npos) << table;
}

}  // namespace
}  // namespace ecml::protocol
