// `ecml localize` and `ecml bench` end to end: real files (GeoTIFF map, KITTI .bin scan, .ecml
// model) written by the test, the built CLI run on them, its JSON checked against the contract
// in docs/output-json.md.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "ecml/geo/geotiff_writer.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/io/oxts.h"
#include "ecml/model/model_file.h"
#include "testing.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kMpp = 1.83;
constexpr double kEast0 = 500000.0, kNorth0 = 4500000.0;

struct Outcome {
  int rc = -1;
  std::string out, err;
};

using ::ecml::testing::Slurp;

std::string Binary() { return std::string(ECML_BINARY_DIR) + "/ecml"; }

Outcome EcmlCommand(const ecml::testing::TempDir& dir, const std::string& command, const std::string& args) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string cmd = Binary() + " " + command + " " + args + " >" + out + " 2>" + err;
  Outcome o;
  const int status = std::system(cmd.c_str());
  o.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = Slurp(out);
  o.err = Slurp(err);
  return o;
}

Outcome Ecml(const ecml::testing::TempDir& dir, const std::string& args) { return EcmlCommand(dir, "localize", args); }

/// Width and height from a PNG's IHDR chunk.
std::pair<int, int> PngSize(const std::string& path) {
  const std::string b = Slurp(path);
  if (b.size() < 24 || b.compare(1, 3, "PNG") != 0) return {-1, -1};
  const auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(b[at]) << 24) | (static_cast<unsigned char>(b[at + 1]) << 16) |
           (static_cast<unsigned char>(b[at + 2]) << 8) | static_cast<unsigned char>(b[at + 3]);
  };
  return {be32(16), be32(20)};
}

void WriteKittiBin(const std::string& path, const std::vector<std::array<float, 4>>& points) {
  std::ofstream out(path, std::ios::binary);
  for (const auto& p : points) out.write(reinterpret_cast<const char*>(p.data()), sizeof(float) * 4);
}

class LocalizeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built: build the ecml target first";
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    Image img(3, 48, 48);
    for (float& v : img.data) v = unit(rng);
    map_ = dir_.file("map.tif");
    geo::WriteGeoTiff(map_, img, geo::GeoTransform::NorthUp(kEast0, kNorth0, kMpp), "EPSG:32632", geo::GeoTiffType::kByte);
    plain_ = dir_.file("plain.tif");
    geo::WriteGeoTiff(plain_, img, geo::GeoTransform{}, "", geo::GeoTiffType::kByte);
    std::vector<std::array<float, 4>> points, ground;
    for (int i = 0; i < 2000; ++i) {
      points.push_back({unit(rng) * 60 - 30, unit(rng) * 60 - 30, unit(rng) * 3 - 1, 0.5f});
      ground.push_back({unit(rng) * 60 - 30, unit(rng) * 60 - 30, -1.7f, 0.5f});
    }
    scan_ = dir_.file("scan.bin");
    WriteKittiBin(scan_, points);
    ground_ = dir_.file("ground.bin");
    WriteKittiBin(ground_, ground);
    model::ModelSpec spec;
    spec.tile_px = 32;
    spec.temperature = 0.05;
    torch::manual_seed(1);
    auto net = model::CreateEnergyNet(spec, torch::kCPU);
    model_ = dir_.file("tiny.ecml");
    model::SaveModelFile(model_, *net);
    model::ModelSpec dense_spec = spec;
    dense_spec.arch = "siamese";
    dense_spec.arch_options = {{"hidden", 8}, {"embed", 4}, {"layers", 2}};
    proposal_ = dir_.file("tiny-siamese.ecml");
    model::SaveModelFile(proposal_, *model::CreateEnergyNet(dense_spec, torch::kCPU));
    common_ = " --model " + model_ + " --proposal-model " + proposal_ +
              " --heading 20 --heading-tolerance 1 --threads 1 --no-progress ";
  }

  ecml::testing::TempDir dir_;
  std::string map_, plain_, scan_, ground_, model_, proposal_, common_;
};

TEST_F(LocalizeCli, JsonReportHasTheContractFieldsInConsistentFrames) {
  const double te = kEast0 + 24.5 * kMpp, tn = kNorth0 - 20.0 * kMpp;
  const std::string heat = dir_.file("heat.png"), overlay = dir_.file("overlay.png");
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--search exhaustive --json --truth " +
                                   std::to_string(te) + "," + std::to_string(tn) + " --heatmap " + heat +
                                   " --overlay " + overlay);
  ASSERT_EQ(o.rc, 0) << o.err;
  const json j = json::parse(o.out);
  for (const char* field : {"x_px", "y_px", "easting", "northing", "crs", "lat", "lon", "heading_deg", "energy",
                            "confidence", "covariance_m2", "heading_std_deg", "entropy", "hypotheses",
                            "pairs_scored", "seconds", "error_m"})
    EXPECT_TRUE(j.contains(field)) << field << " missing in " << o.out;
  // 17 x 17 tile centres (32 px tiles on 48 px) x 3 headings.
  EXPECT_EQ(j["pairs_scored"].get<int>(), 17 * 17 * 3);
  const double x = j["x_px"], y = j["y_px"];
  EXPECT_GE(x, 16.0);
  EXPECT_LE(x, 32.0);
  EXPECT_GE(y, 16.0);
  EXPECT_LE(y, 32.0);
  EXPECT_EQ(j["crs"], "EPSG:32632");
  EXPECT_NEAR(j["easting"].get<double>(), kEast0 + x * kMpp, 1e-3);
  EXPECT_NEAR(j["northing"].get<double>(), kNorth0 - y * kMpp, 1e-3);
  EXPECT_NEAR(j["lon"].get<double>(), 9.0 + x * kMpp / (111320.0 * std::cos(40.65 * kPi / 180)), 1e-4);
  EXPECT_NEAR(j["error_m"].get<double>(),
              std::hypot(j["easting"].get<double>() - te, j["northing"].get<double>() - tn), 1e-3);
  const double h = j["heading_deg"];
  EXPECT_GE(h, 19.0);
  EXPECT_LE(h, 21.0);
  EXPECT_GE(j["confidence"].get<double>(), 0.0);
  EXPECT_LE(j["confidence"].get<double>(), 1.0);
  EXPECT_EQ(j["covariance_m2"].size(), 2u);
  EXPECT_LE(j["entropy"].get<double>(), std::log(17.0 * 17.0 * 3.0) + 1e-6);
  ASSERT_FALSE(j["hypotheses"].empty());
  double mass = 0;
  for (const auto& hyp : j["hypotheses"]) mass += hyp["probability"].get<double>();
  EXPECT_LE(mass, 1.0 + 1e-6);
  EXPECT_EQ(j["searched_px"], json::array({16.0, 16.0, 32.0, 32.0}));  // half a 32-px tile in from the border
  // The 48-px working grid scaled up 11 times (to at least 512 px), a key beneath: the scale bar and
  // swatches, and the heatmap's colour bar too.
  EXPECT_EQ(PngSize(heat).first, 48 * 11);
  EXPECT_GT(PngSize(heat).second, PngSize(overlay).second);
  EXPECT_EQ(PngSize(overlay).first, 48 * 11);
  EXPECT_GT(PngSize(overlay).second, 48 * 11 + 40);
}

/// The backticked names in the first column of the `ecml localize --json` table of docs/output-json.md.
std::set<std::string> DocumentedContractFields() {
  std::ifstream in(std::string(ECML_SOURCE_DIR) + "/docs/output-json.md");
  std::string line;
  bool inside = false;
  std::set<std::string> fields;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) inside = line.find("ecml localize --json") != std::string::npos;
    if (!inside || line.rfind("| `", 0) != 0) continue;
    const std::string first = line.substr(1, line.find('|', 1) - 1);
    for (std::size_t a = first.find('`'); a != std::string::npos;) {
      const std::size_t b = first.find('`', a + 1);
      if (b == std::string::npos) break;
      fields.insert(first.substr(a + 1, b - a - 1));
      a = first.find('`', b + 1);
    }
  }
  return fields;
}

// The truth in the map file's CRS, or as latitude and longitude: the same error. A map in
// degrees (EPSG:4326) takes --truth in degrees too, not in the working UTM zone's metres.
TEST_F(LocalizeCli, TheTruthIsReadInTheMapFilesCrsOrAsLatitudeAndLongitude) {
  const auto map = geo::SatelliteMap::Load(map_);
  const EastNorth truth{kEast0 + 24.5 * kMpp, kNorth0 - 20.0 * kMpp};
  const LatLon ll = map.PixelToLatLon(map.CrsToPixel(truth));
  auto error_with = [&](const std::string& map_path, const std::string& flag) {
    const Outcome o = Ecml(dir_, "--map " + map_path + " --scan " + scan_ + common_ + "--search exhaustive --json " + flag);
    EXPECT_EQ(o.rc, 0) << o.err;
    return o.rc == 0 ? json::parse(o.out)["error_m"].get<double>() : -1.0;
  };
  char buf[128];
  std::snprintf(buf, sizeof buf, "--truth %.4f,%.4f", truth.easting, truth.northing);
  const double by_crs = error_with(map_, buf);
  std::snprintf(buf, sizeof buf, "--truth-latlon %.9f,%.9f", ll.lat, ll.lon);
  const double by_latlon = error_with(map_, buf);
  EXPECT_NEAR(by_crs, by_latlon, 0.01);
  // A KITTI OXTS record's latitude and longitude (its yaw may give the heading prior too).
  io::OxtsRecord record;
  record.lat = ll.lat, record.lon = ll.lon, record.yaw = DegToRad(12.0);
  const std::string oxts = dir_.file("truth.txt");
  io::WriteOxts(oxts, record);
  EXPECT_NEAR(error_with(map_, "--truth-from-oxts " + oxts), by_latlon, 0.01);
  EXPECT_NE(Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--truth 1,2 --truth-from-oxts " + oxts).rc, 0);
  const Outcome missing = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--truth-from-oxts /nonexistent/o.txt");
  EXPECT_EQ(missing.rc, 1);
  EXPECT_NE(missing.err.find("/nonexistent/o.txt"), std::string::npos) << missing.err;
  // The same image georeferenced in degrees: its working grid is UTM, its truth in degrees.
  const std::string degrees = dir_.file("degrees.tif");
  const double dlat = kMpp / 111200.0, dlon = kMpp / (111320.0 * std::cos(DegToRad(ll.lat)));
  geo::WriteGeoTiff(degrees, map.rgb(), geo::GeoTransform{{ll.lon - 24.5 * dlon, dlon, 0, ll.lat + 20.0 * dlat, 0, -dlat}},
                    "EPSG:4326", geo::GeoTiffType::kByte);
  std::snprintf(buf, sizeof buf, "--truth %.9f,%.9f", ll.lon, ll.lat);
  const double in_degrees = error_with(degrees, buf);
  EXPECT_GE(in_degrees, 0.0);
  EXPECT_LT(in_degrees, 100.0);  // metres: a truth taken as UTM metres would be thousands of km away
  EXPECT_EQ(Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--truth 1,2 --truth-latlon 3,4").rc == 0, false);
}

// A resolution for plain images given with a georeferenced map is ignored, and the warning names
// the flag (the library's warnings name fields, as its errors do; the command rewrites both).
TEST_F(LocalizeCli, AResolutionGivenForAGeoreferencedMapIsIgnoredWithAWarningNamingTheFlag) {
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--search exhaustive --json --map-mpp 0.5");
  ASSERT_EQ(o.rc, 0) << o.err;
  EXPECT_NE(o.err.find("is georeferenced: its own resolution is used"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("--map-mpp 0.5 m/px"), std::string::npos) << o.err;
  EXPECT_EQ(o.err.find("source_mpp"), std::string::npos) << o.err;
}

// Half a tile at each border is never searched: an estimate on the searched area's edge, or a
// truth outside it, is said on stderr, naming the area; the answer still comes (exit 0).
TEST_F(LocalizeCli, AnEstimateOnTheSearchedAreasEdgeOrATruthOutsideItIsWarnedAbout) {
  // A 2 x 2 region of interest: every pose lies on its edge.
  const std::string corner = std::to_string(kEast0 + 4 * kMpp) + "," + std::to_string(kNorth0 - 4 * kMpp);
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ +
                                   "--search exhaustive --json --roi 20,20,21,21 --truth " + corner);
  ASSERT_EQ(o.rc, 0) << o.err;
  EXPECT_EQ(json::parse(o.out)["searched_px"], json::array({20.0, 20.0, 21.0, 21.0}));
  EXPECT_NE(o.err.find("the estimate lies on the edge of the searched area (tile centres x 20 .. 21, y 20 .. 21 px"),
            std::string::npos) << o.err;
  EXPECT_NE(o.err.find("the truth lies outside the searched area"), std::string::npos) << o.err;
  // The whole map's area, with the truth inside it: no truth warning.
  const std::string inside = std::to_string(kEast0 + 24 * kMpp) + "," + std::to_string(kNorth0 - 24 * kMpp);
  const Outcome whole = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--search exhaustive --truth " + inside);
  ASSERT_EQ(whole.rc, 0) << whole.err;
  EXPECT_EQ(whole.err.find("the truth lies outside"), std::string::npos) << whole.err;
  EXPECT_NE(whole.out.find("searched   tile centres x 16.00 .. 32.00, y 16.00 .. 32.00 px"), std::string::npos) << whole.out;
}

TEST_F(LocalizeCli, JsonFieldsAreExactlyTheDocumentedContract) {
  const std::set<std::string> documented = DocumentedContractFields();
  ASSERT_GE(documented.size(), 20u) << "the contract table of docs/output-json.md was not found";
  // The default cascade with a truth on a georeferenced map writes every documented field.
  const double te = kEast0 + 24.5 * kMpp, tn = kNorth0 - 20.0 * kMpp;
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--json --proposals 2 --truth " +
                                   std::to_string(te) + "," + std::to_string(tn));
  ASSERT_EQ(o.rc, 0) << o.err;
  const json j = json::parse(o.out);
  for (const std::string& field : documented) EXPECT_TRUE(j.contains(field)) << field << " missing in " << o.out;
  for (const auto& [key, value] : j.items())
    EXPECT_TRUE(documented.count(key)) << key << " is written but not in the contract table of docs/output-json.md";
}

TEST_F(LocalizeCli, AFixFromAFewPointsIsUnreliableAndRequireReliableMakesItExitThree) {
  // Twelve points above the sensor: a BEV with almost nothing to match.
  std::vector<std::array<float, 4>> sparse;
  for (int i = 0; i < 12; ++i) sparse.push_back({-20.0f + 3.5f * i, 5.0f, 0.5f, 0.5f});
  const std::string scan = dir_.file("sparse.bin");
  WriteKittiBin(scan, sparse);
  const std::string args = "--map " + map_ + " --scan " + scan + common_ + "--search exhaustive --json";
  const Outcome o = Ecml(dir_, args);
  ASSERT_EQ(o.rc, 0) << o.err;  // an unreliable fix is an answer, not an error
  const json j = json::parse(o.out);
  ASSERT_TRUE(j.contains("reliable")) << o.out;
  EXPECT_FALSE(j["reliable"].get<bool>());
  const auto reasons = j["reasons"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(reasons.begin(), reasons.end(), "few-points"), reasons.end()) << o.out;
  EXPECT_LT(j["reliability"]["bev_pixels"].get<int>(), 60);
  EXPECT_GT(j["reliability"]["map_texture"].get<double>(), 0.01);  // a random map is all texture
  const Outcome strict = Ecml(dir_, args + " --require-reliable");
  EXPECT_EQ(strict.rc, 3) << strict.err;
  EXPECT_EQ(json::parse(strict.out)["reliable"], false);  // the answer is still printed
  // The readable summary says so too.
  const Outcome text = Ecml(dir_, "--map " + map_ + " --scan " + scan + common_ + "--search exhaustive");
  EXPECT_NE(text.out.find("reliable   NO"), std::string::npos) << text.out;
  // Thresholds are options, checked.
  EXPECT_NE(Ecml(dir_, args + " --reliable-min-confidence 2").rc, 0);
}

TEST_F(LocalizeCli, TwoStageSummaryIsReadable) {
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + model_ +
                                   " --heading 20 --heading-tolerance 1 --threads 1 --no-progress --search two-stage");
  ASSERT_EQ(o.rc, 0) << o.err;
  EXPECT_NE(o.out.find("confidence"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("two-stage"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("EPSG:32632"), std::string::npos) << o.out;
}

// The default search: the dense model scores all 17 x 17 x 3 poses, the CCT the neighbourhoods
// of its best distinct proposals; the JSON names both stages and the proposal posterior's
// coverage of the refined poses.
TEST_F(LocalizeCli, CascadeIsTheDefaultAndReportsItsStages) {
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ +
                                   "--json --proposals 2 --proposal-radius-px 1 --proposal-radius-deg 0 --proposal-nms-px 4");
  ASSERT_EQ(o.rc, 0) << o.err;
  const json j = json::parse(o.out);
  EXPECT_EQ(j["search"], "cascade");
  ASSERT_EQ(j["stages"].size(), 2u);
  EXPECT_EQ(j["stages"][0]["name"], "proposal");
  EXPECT_EQ(j["stages"][0]["pairs"].get<int>(), 17 * 17 * 3);
  EXPECT_EQ(j["stages"][1]["name"], "refine");
  const int refined = j["stages"][1]["pairs"].get<int>();
  EXPECT_GE(refined, 2);           // two proposals at least 4 px apart, each at least itself
  EXPECT_LE(refined, 2 * 3 * 3);   // +-1 px, one heading each
  EXPECT_EQ(j["pairs_scored"].get<int>(), 17 * 17 * 3 + refined);
  const double coverage = j["cascade"]["coverage"];
  EXPECT_GT(coverage, 0.0);
  EXPECT_LE(coverage, 1.0 + 1e-9);
  EXPECT_LE(j["cascade"]["refine_confidence"].get<double>(), coverage + 1e-9);
  EXPECT_GE(j["confidence"].get<double>(), 0.0);
  EXPECT_LE(j["confidence"].get<double>(), 1.0 + 1e-9);
  EXPECT_GE(j["heading_deg"].get<double>(), 19.0);
  EXPECT_LE(j["heading_deg"].get<double>(), 21.0);
  // A dense --model alone is searched exhaustively, in one stage.
  const Outcome d = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + proposal_ +
                                   " --heading 20 --heading-tolerance 1 --threads 1 --no-progress --json");
  ASSERT_EQ(d.rc, 0) << d.err;
  const json dj = json::parse(d.out);
  EXPECT_EQ(dj["search"], "exhaustive");
  ASSERT_EQ(dj["stages"].size(), 1u);
  EXPECT_EQ(dj["stages"][0]["name"], "dense");
  EXPECT_EQ(dj["pairs_scored"].get<int>(), 17 * 17 * 3);
  // A CCT as the proposal model is refused with the reason.
  const Outcome bad = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + model_ + " --proposal-model " +
                                     model_ + " --heading 20 --no-progress");
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.err.find("the cascade's proposals need a dense one"), std::string::npos) << bad.err;
}

TEST_F(LocalizeCli, ADenseModelWithALargerBevSearchesTheTilesPositionsAsACascadeProposalToo) {
  // A siamese whose 48-px BEV sees 8 px around its 32-px tiles: the same poses as the tile-sized
  // one, alone (four turned views by default) and proposing for the CCT; the reliability evidence
  // reads the tile's own BEV, as for any other model.
  model::ModelSpec spec = model::LoadModelFile(proposal_, torch::kCPU)->spec();
  spec.bev_px = 48;
  torch::manual_seed(5);
  const std::string context = dir_.file("tiny-siamese-context.ecml");
  model::SaveModelFile(context, *model::CreateEnergyNet(spec, torch::kCPU));
  // The evidence counts the BEV at the answer's heading: the tile-sized model held to that heading
  // counts the same.
  const std::string args = "--map " + map_ + " --scan " + scan_ + " --threads 1 --no-progress --json --template-turn-deg 0";
  const Outcome wide = Ecml(dir_, args + " --heading 20 --heading-tolerance 1 --model " + context + " --overlay " +
                                      dir_.file("context-overlay.png"));
  ASSERT_EQ(wide.rc, 0) << wide.err;
  const json w = json::parse(wide.out);
  const Outcome plain = Ecml(dir_, args + " --heading " + std::to_string(w["heading_deg"].get<double>()) +
                                       " --heading-tolerance 0 --model " + proposal_);
  ASSERT_EQ(plain.rc, 0) << plain.err;
  const json p = json::parse(plain.out);
  EXPECT_EQ(w["pairs_scored"].get<int>(), 17 * 17 * 3);
  EXPECT_EQ(w["test_time_turns"], 4);
  EXPECT_EQ(w["reliability"]["bev_pixels"], p["reliability"]["bev_pixels"]);
  EXPECT_TRUE(fs::exists(dir_.file("context-overlay.png")));
  // The CCT refines what the context model proposes, with `extra` flags.
  const auto cascade_with = [&](const std::string& extra) {
    return Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + model_ + " --proposal-model " + context +
                          extra + " --heading 20 --heading-tolerance 1 --threads 1 --no-progress --json");
  };
  const Outcome cascade = cascade_with("");
  ASSERT_EQ(cascade.rc, 0) << cascade.err;
  const json c = json::parse(cascade.out);
  EXPECT_EQ(c["stages"][0]["pairs"].get<int>(), 17 * 17 * 3);
  // A --proposal-model alone proposes at the dense search's own four views.
  EXPECT_EQ(c["cascade"]["proposal_models"], json::array({context}));
  EXPECT_EQ(c["cascade"]["proposal_test_time_turns"], 4);
  // Pooled proposals: the two dense models at two views each, as the report says.
  const std::string pair = " --proposal-ensemble-with " + proposal_ + " --proposal-test-time-turns 2";
  const Outcome pooled = cascade_with(pair);
  ASSERT_EQ(pooled.rc, 0) << pooled.err;
  const json q = json::parse(pooled.out);
  EXPECT_EQ(q["search"], "cascade");
  EXPECT_EQ(q["cascade"]["proposal_models"], json::array({context, proposal_}));
  EXPECT_EQ(q["cascade"]["proposal_test_time_turns"], 2);
  EXPECT_EQ(q["stages"][0]["pairs"].get<int>(), 17 * 17 * 3);
  // The default: the refined energies pooled with the proposals' (the posterior at 1), the answer
  // at the chosen proposal's pose.
  EXPECT_EQ(q["cascade"]["proposal_pool_weight"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(q["temperature"].get<double>(), 1.0);
  EXPECT_EQ(q["cascade"]["pose"], "proposal");
  const std::vector<double> mass = q["cascade"]["proposal_mass"];
  ASSERT_FALSE(mass.empty());
  double total = 0;
  for (double m : mass) total += m;
  EXPECT_NEAR(total, 1.0, 1e-9);
  EXPECT_LT(q["cascade"]["chosen_proposal"].get<std::size_t>(), mass.size());
  // --model's energy alone, at the lowest refined energy: the same poses refined, the posterior at
  // the model's temperature, another energy.
  const Outcome alone = cascade_with(pair + " --proposal-pool-weight 0 --cascade-pose refined");
  ASSERT_EQ(alone.rc, 0) << alone.err;
  const json pw = json::parse(alone.out);
  EXPECT_EQ(pw["cascade"]["proposal_pool_weight"].get<double>(), 0.0);
  EXPECT_EQ(pw["cascade"]["pose"], "refined");
  EXPECT_EQ(pw["stages"][1]["pairs"], q["stages"][1]["pairs"]);
  EXPECT_NE(pw["temperature"].get<double>(), 1.0);
  EXPECT_NE(pw["energy"].get<double>(), q["energy"].get<double>());
  // A CCT among the proposals is refused, naming the file.
  const Outcome bad = cascade_with(" --proposal-ensemble-with " + model_);
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.err.find("--proposal-ensemble-with " + model_), std::string::npos) << bad.err;
}

TEST_F(LocalizeCli, EnsembleWithPoolsEnergiesOverTemperaturesAndNamesAMismatchedFile) {
  const std::string args = "--map " + map_ + " --scan " + scan_ + " --heading 20 --heading-tolerance 1 --threads 1 "
                           "--no-progress --json --search exhaustive --model " + model_;
  const Outcome alone = Ecml(dir_, args);
  ASSERT_EQ(alone.rc, 0) << alone.err;
  const json a = json::parse(alone.out);
  EXPECT_EQ(a["ensemble_with"], json::array());
  // A model pooled with itself (once as a file, once through a folder holding only it): the
  // mean of E / T equals E / T, so the posterior at temperature 1 is the model's own at T.
  const fs::path folder = dir_.file("members");
  fs::create_directories(folder);
  fs::copy_file(model_, folder / "copy.ecml");
  std::ofstream(folder / "notes.txt") << "not a model\n";
  const Outcome pooled = Ecml(dir_, args + " --ensemble-with " + model_ + " --ensemble-with " + folder.string());
  ASSERT_EQ(pooled.rc, 0) << pooled.err;
  const json p = json::parse(pooled.out);
  EXPECT_EQ(p["ensemble_with"], json::array({model_, (folder / "copy.ecml").string()}));
  EXPECT_EQ(p["x_px"], a["x_px"]);
  EXPECT_EQ(p["y_px"], a["y_px"]);
  EXPECT_EQ(p["heading_deg"], a["heading_deg"]);
  EXPECT_DOUBLE_EQ(p["temperature"].get<double>(), 1.0);
  EXPECT_NEAR(p["energy"].get<double>(), a["energy"].get<double>() / 0.05, 1e-3 * std::abs(a["energy"].get<double>() / 0.05));
  EXPECT_NEAR(p["confidence"].get<double>(), a["confidence"].get<double>(), 1e-4);
  EXPECT_NEAR(p["entropy"].get<double>(), a["entropy"].get<double>(), 1e-3);
  EXPECT_EQ(p["pairs_scored"], a["pairs_scored"]);
  // The readable summary says an ensemble ran.
  const Outcome summary = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --heading 20 --heading-tolerance 1 "
                                     "--threads 1 --no-progress --search exhaustive --model " + model_ +
                                     " --ensemble-with " + model_);
  ASSERT_EQ(summary.rc, 0) << summary.err;
  EXPECT_NE(summary.out.find("2 model(s) x 1 view(s), energies pooled"), std::string::npos) << summary.out;
  // Test-time turns: the model alone seen four ways, each view one more dense pass per heading.
  const Outcome turned = Ecml(dir_, args + " --test-time-turns 4");
  ASSERT_EQ(turned.rc, 0) << turned.err;
  const json t = json::parse(turned.out);
  EXPECT_EQ(t["test_time_turns"], 4);
  EXPECT_EQ(t["ensemble_with"], json::array());
  EXPECT_DOUBLE_EQ(t["temperature"].get<double>(), 1.0);
  EXPECT_EQ(t["pairs_scored"], a["pairs_scored"]);
  EXPECT_EQ(a["test_time_turns"], 1);
  EXPECT_NE(Ecml(dir_, args + " --test-time-turns 3").rc, 0);
  const Outcome mirrored = Ecml(dir_, args + " --test-time-turns 2 --test-time-mirror");
  ASSERT_EQ(mirrored.rc, 0) << mirrored.err;
  const json m = json::parse(mirrored.out);
  EXPECT_EQ(m["test_time_mirror"], true);
  EXPECT_EQ(a["test_time_mirror"], false);
  EXPECT_EQ(m["pairs_scored"], a["pairs_scored"]);
  // A member of another tile size is refused, naming its file.
  model::ModelSpec wide;
  wide.tile_px = 40;
  const std::string wrong = dir_.file("tile40.ecml");
  model::SaveModelFile(wrong, *model::CreateEnergyNet(wide, torch::kCPU));
  const Outcome bad = Ecml(dir_, args + " --ensemble-with " + wrong);
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.err.find(wrong), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("40 px"), std::string::npos) << bad.err;
  // A CCT pooled under the cascade is refused with what to do instead; a folder without models too.
  const Outcome cascade = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--ensemble-with " + model_);
  EXPECT_NE(cascade.rc, 0);
  EXPECT_NE(cascade.err.find("--search two-stage or exhaustive"), std::string::npos) << cascade.err;
  // A CCT pooled with a dense --model would be searched over every pose: refused with the way out.
  const Outcome mixed = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + proposal_ +
                                       " --heading 20 --heading-tolerance 1 --threads 1 --no-progress --ensemble-with " +
                                       model_);
  EXPECT_NE(mixed.rc, 0);
  EXPECT_NE(mixed.err.find("would be searched over every pose"), std::string::npos) << mixed.err;
  const fs::path empty = dir_.file("empty");
  fs::create_directories(empty);
  const Outcome none = Ecml(dir_, args + " --ensemble-with " + empty.string());
  EXPECT_NE(none.rc, 0);
  EXPECT_NE(none.err.find("without .ecml model files"), std::string::npos) << none.err;
}

/// ecml localize's arguments for the bundled scene in `demo` (data/demo): its map, scan, compass
/// and truth, one thread, JSON.
std::string DemoSceneArgs(const fs::path& demo) {
  const auto word = [](const fs::path& p) {  // the file's one value, without its newline
    std::string v = Slurp(p.string());
    v.erase(v.find_last_not_of(" \r\n") + 1);
    return v;
  };
  return "--map " + (demo / "map.tif").string() + " --scan " + (demo / "scan.bin").string() + " --heading " +
         word(demo / "compass_deg.txt") + " --truth " + word(demo / "truth_en.txt") +
         " --threads 1 --no-progress --json";
}

// The default: the shipped dense model pooled with its 96-px-BEV partner, each seen twice (as given
// and turned half way); --model searches that model alone, a dense one at four quarter turns.
TEST_F(LocalizeCli, TheDefaultIsTheShippedPairSeenTwiceAndFindsTheBundledScene) {
  const fs::path models = fs::path(ECML_SOURCE_DIR) / "models", demo = fs::path(ECML_SOURCE_DIR) / "data" / "demo";
  if (!fs::exists(models / "siamese.ecml")) GTEST_SKIP() << "no shipped model in " << models;
  const std::string args = DemoSceneArgs(demo);
  const Outcome o = Ecml(dir_, args);
  ASSERT_EQ(o.rc, 0) << o.err;
  const json j = json::parse(o.out);
  const bool partner = fs::exists(models / "siamese-context96-v2.ecml");
  ASSERT_EQ(j["ensemble_with"].size(), partner ? 1u : 0u) << o.out;
  if (partner) {
    EXPECT_EQ(fs::path(j["ensemble_with"][0].get<std::string>()).filename(), "siamese-context96-v2.ecml");
  }
  EXPECT_EQ(j["test_time_turns"], partner ? 2 : 4);  // the pair twice each; one dense model four times
  EXPECT_DOUBLE_EQ(j["temperature"].get<double>(), 1.0);
  EXPECT_EQ(j["search"], "exhaustive");
  EXPECT_EQ(j["template_turn_deg"].get<double>(), 2.0);  // templates turned by up to 2 degrees
  EXPECT_LT(j["error_m"].get<double>(), 10.0) << o.out;  // the demo scene is a suburb no training used
  EXPECT_TRUE(j["reliable"].get<bool>()) << o.out;
  // --model: that model alone; one view of it is at the model's own temperature.
  const Outcome single = Ecml(dir_, args + " --model " + (models / "siamese.ecml").string() + " --test-time-turns 1");
  ASSERT_EQ(single.rc, 0) << single.err;
  const json s1 = json::parse(single.out);
  EXPECT_EQ(s1["ensemble_with"], json::array());
  const Outcome alone = Ecml(dir_, args + " --model " + (models / "siamese.ecml").string());
  ASSERT_EQ(alone.rc, 0) << alone.err;
  EXPECT_EQ(json::parse(alone.out)["test_time_turns"], 4);
  EXPECT_EQ(s1["test_time_turns"], 1);
  EXPECT_NE(s1["temperature"].get<double>(), 1.0);
  // --ensemble-with replaces the default partner: the shipped ensemble as a folder, four models.
  if (fs::is_directory(models / "siamese-ensemble")) {
    const Outcome pooled = Ecml(dir_, args + " --test-time-turns 1 --ensemble-with " + (models / "siamese-ensemble").string());
    ASSERT_EQ(pooled.rc, 0) << pooled.err;
    const json p = json::parse(pooled.out);
    EXPECT_GE(p["ensemble_with"].size(), 1u);
    for (const json& f : p["ensemble_with"]) EXPECT_NE(f.get<std::string>().find("siamese-ensemble"), std::string::npos) << f;
    EXPECT_LT(p["error_m"].get<double>(), 10.0) << pooled.out;
  }
}

// --template-turn-deg: the dense models score each heading from the BEV at the nearest multiple of
// twice the angle, their templates turned; on the bundled scene that finds the exact default's fix.
TEST_F(LocalizeCli, TurnedTemplatesFindTheBundledSceneAsTheExactDefaultDoes) {
  const fs::path models = fs::path(ECML_SOURCE_DIR) / "models", demo = fs::path(ECML_SOURCE_DIR) / "data" / "demo";
  if (!fs::exists(models / "siamese.ecml")) GTEST_SKIP() << "no shipped model in " << models;
  const std::string args = DemoSceneArgs(demo);
  const Outcome exact = Ecml(dir_, args + " --template-turn-deg 0");
  const Outcome turned = Ecml(dir_, args + " --template-turn-deg 2");
  ASSERT_EQ(exact.rc, 0) << exact.err;
  ASSERT_EQ(turned.rc, 0) << turned.err;
  const json e = json::parse(exact.out), t = json::parse(turned.out);
  EXPECT_EQ(e["template_turn_deg"].get<double>(), 0.0);
  EXPECT_EQ(t["template_turn_deg"].get<double>(), 2.0);
  EXPECT_LT(t["error_m"].get<double>(), 10.0) << turned.out;
  EXPECT_LE(std::hypot(t["x_px"].get<double>() - e["x_px"].get<double>(), t["y_px"].get<double>() - e["y_px"].get<double>()),
            1.5) << exact.out << "\n" << turned.out;
  EXPECT_LE(std::abs(t["heading_deg"].get<double>() - e["heading_deg"].get<double>()), 1.01);
  const Outcome bad = Ecml(dir_, args + " --template-turn-deg -1");
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.err.find("--template-turn-deg"), std::string::npos) << bad.err;
}

// --map-standardize: the dense models read the map through its own colour statistics, so a map
// of the same place from a camera with another colour balance (a gain and an offset per
// channel) gives the same fix.
TEST_F(LocalizeCli, AStandardizedMapGivesTheSameFixThroughAnotherCamerasColours) {
  const fs::path models = fs::path(ECML_SOURCE_DIR) / "models", demo = fs::path(ECML_SOURCE_DIR) / "data" / "demo";
  if (!fs::exists(models / "siamese.ecml")) GTEST_SKIP() << "no shipped model in " << models;
  const auto map = geo::SatelliteMap::Load((demo / "map.tif").string());
  Image other = map.rgb();
  const float gain[3] = {0.7f, 0.9f, 0.6f}, offset[3] = {0.1f, 0.02f, 0.15f};
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < other.height; ++y)
      for (int x = 0; x < other.width; ++x) other.at(c, y, x) = other.at(c, y, x) * gain[c] + offset[c];
  const std::string shifted = dir_.file("other-camera.tif");
  geo::WriteGeoTiff(shifted, other, map.transform(), map.crs_wkt(), geo::GeoTiffType::kByte);
  std::string args = DemoSceneArgs(demo) + " --map-standardize";
  const Outcome a = Ecml(dir_, args);
  ASSERT_EQ(a.rc, 0) << a.err;
  args.replace(args.find((demo / "map.tif").string()), (demo / "map.tif").string().size(), shifted);
  const Outcome b = Ecml(dir_, args);
  ASSERT_EQ(b.rc, 0) << b.err;
  const json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_LT(ja["error_m"].get<double>(), 10.0) << a.out;
  EXPECT_LE(std::hypot(ja["x_px"].get<double>() - jb["x_px"].get<double>(), ja["y_px"].get<double>() - jb["y_px"].get<double>()),
            1.01) << a.out << "\n" << b.out;
  EXPECT_NEAR(ja["confidence"].get<double>(), jb["confidence"].get<double>(), 0.05);
}

TEST_F(LocalizeCli, BatchWritesOneJsonLinePerFrame) {
  const std::string manifest = dir_.file("frames.csv");
  std::ofstream(manifest) << "map,scan,heading_deg\nmap.tif,scan.bin,20\nplain.tif,scan.bin,\n" << map_ << ",scan.bin,-90\n";
  const Outcome o = Ecml(dir_, "--batch " + manifest + " --model " + model_ + " --map-mpp 1.83 --heading-tolerance 1 --threads 1 --no-progress" +
                                   " --search two-stage --stride-px 8 --stride-deg 45 --top-k 2 --refine-px 1 --refine-deg 1");
  ASSERT_EQ(o.rc, 0) << o.err;
  std::istringstream lines(o.out);
  std::string line;
  std::vector<json> rows;
  while (std::getline(lines, line)) rows.push_back(json::parse(line));
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(rows[0].contains("lat"));
  EXPECT_FALSE(rows[1].contains("lat"));  // the plain map has no georeference
  EXPECT_TRUE(rows[0].contains("heading_prior_deg"));
  EXPECT_FALSE(rows[1].contains("heading_prior_deg"));  // empty heading: the full circle
  // Coarse 3 x 3 positions x 8 headings, then at most 2 x 3 x 3 x 3 refined poses.
  EXPECT_GE(rows[1]["pairs_scored"].get<int>(), 3 * 3 * 8);
  EXPECT_LE(rows[1]["pairs_scored"].get<int>(), 3 * 3 * 8 + 2 * 27);
  EXPECT_NEAR(rows[2]["heading_deg"].get<double>(), -90.0, 1.0 + 1e-9);
}

// A KITTI raw drive written in its own layout: the heading prior comes from each frame's OXTS
// yaw (plus seeded noise), the OXTS position only gives error_m.
TEST_F(LocalizeCli, DriveUsesEachFramesOxtsYawAsThePrior) {
  const fs::path drive = dir_.path() / "drive";
  fs::create_directories(drive / "velodyne_points" / "data");
  fs::create_directories(drive / "oxts" / "data");
  const auto truth = geo::SatelliteMap::Load(map_).PixelToLatLon(PixelXY{24, 22});
  const double yaws[] = {0.3, -2.0};
  std::ofstream stamps(drive / "velodyne_points" / "timestamps.txt");
  for (int i = 0; i < 2; ++i) {
    const std::string name = "000000000" + std::to_string(i);
    fs::copy_file(scan_, drive / "velodyne_points" / "data" / (name + ".bin"));
    std::ofstream oxts(drive / "oxts" / "data" / (name + ".txt"));
    oxts.precision(12);
    oxts << truth.lat << " " << truth.lon << " 100 0 0 " << yaws[i];
    for (int k = 6; k < 25; ++k) oxts << " 0";
    oxts << " 4 8 4 4 4\n";
    stamps << "2011-09-26 13:02:2" << i << ".000000000\n";
  }
  stamps.close();
  const Outcome o = Ecml(dir_, "--drive " + drive.string() + " --map " + map_ + " --model " + model_ +
                                   " --proposal-model " + proposal_ + " --heading-tolerance 1 --heading-noise 5 --seed 3 --threads 1 --no-progress");
  ASSERT_EQ(o.rc, 0) << o.err;
  std::istringstream lines(o.out);
  std::string line;
  int n = 0;
  for (; std::getline(lines, line); ++n) {
    const json j = json::parse(line);
    const double yaw_deg = yaws[n] * 180.0 / kPi;
    EXPECT_NEAR(j["truth_heading_deg"].get<double>(), yaw_deg, 1e-9);
    const double prior = j["heading_prior_deg"];
    EXPECT_NEAR(prior, yaw_deg, 5.0);
    EXPECT_NE(prior, yaw_deg);  // the noise was added
    EXPECT_LE(std::abs(j["heading_deg"].get<double>() - prior), 1.0 + 1e-9);
    // error_m: from the OXTS position, the map pixel (24, 22).
    EXPECT_NEAR(j["error_m"].get<double>(),
                std::hypot(j["x_px"].get<double>() - 24, j["y_px"].get<double>() - 22) * kMpp, 1e-3);
  }
  EXPECT_EQ(n, 2);
}

TEST_F(LocalizeCli, HeadingOutsideRangeIsAnErrorAndWritesNothing) {
  const std::string heat = dir_.file("never.png");
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + model_ + " --heading 400 --heatmap " + heat);
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find("--heading: must be within -360..360, got 400"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(heat));
  EXPECT_TRUE(o.out.empty());
}

TEST_F(LocalizeCli, ScanWithoutPointsAboveTheThresholdIsAnError) {
  const std::string heat = dir_.file("never.png");
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + ground_ + common_ + "--heatmap " + heat);
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find("no points above the height threshold"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(heat));
  EXPECT_TRUE(o.out.empty());
}

TEST_F(LocalizeCli, ScanOverThePointCeilingIsRefusedNamingTheLimit) {
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--max-points 1000");
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find(scan_), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("limit of 1000 points"), std::string::npos) << o.err;
  EXPECT_TRUE(o.out.empty());
}

TEST_F(LocalizeCli, MapOverThePixelCeilingIsRefusedNamingTheFlag) {
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + common_ + "--max-map-pixels 100");
  EXPECT_EQ(o.rc, 1) << o.err;
  EXPECT_NE(o.err.find(map_), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("more than the limit of 100 px (--max-map-pixels)"), std::string::npos) << o.err;
  EXPECT_TRUE(o.out.empty());
}

TEST_F(LocalizeCli, MapWithoutGeoreferenceNeedsMapMpp) {
  Outcome o = Ecml(dir_, "--map " + plain_ + " --scan " + scan_ + common_);
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find("no georeference"), std::string::npos) << o.err;
  // The library names the field, the command its flag.
  EXPECT_NE(o.err.find("pass its resolution (--map-mpp, metres per pixel)"), std::string::npos) << o.err;
  EXPECT_EQ(o.err.find('`'), std::string::npos) << o.err;
  o = Ecml(dir_, "--map " + plain_ + " --scan " + scan_ + common_ + "--map-mpp 1.83 --json");
  ASSERT_EQ(o.rc, 0) << o.err;
  EXPECT_FALSE(json::parse(o.out).contains("easting"));
}

TEST_F(LocalizeCli, MapSmallerThanOneTileIsAnError) {
  const std::string small = dir_.file("small.tif");
  geo::WriteGeoTiff(small, Image(3, 20, 40, 0.5f), geo::GeoTransform::NorthUp(kEast0, kNorth0, kMpp), "EPSG:32632",
                    geo::GeoTiffType::kByte);
  const Outcome o = Ecml(dir_, "--map " + small + " --scan " + scan_ + common_);
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find("smaller than one 32 x 32 px tile"), std::string::npos) << o.err;
}

TEST_F(LocalizeCli, UnreadableModelFileIsAnError) {
  const std::string bad = dir_.file("bad.ecml");
  std::ofstream(bad) << "not a model";
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --model " + bad + " --heading 0 --search two-stage");
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find(bad), std::string::npos) << o.err;
  EXPECT_EQ(o.err.find("internal error"), std::string::npos) << o.err;
}

TEST_F(LocalizeCli, WithoutAShippedModelTheErrorSaysHowToGetOne) {
  const fs::path shipped = fs::path(ECML_SOURCE_DIR) / "models" / "siamese.ecml";
  const fs::path beside = fs::path(ECML_BINARY_DIR) / ".." / "models" / "siamese.ecml";
  if (fs::exists(shipped) || fs::exists(beside)) GTEST_SKIP() << "a model is shipped: " << shipped;
  const Outcome o = Ecml(dir_, "--map " + map_ + " --scan " + scan_ + " --heading 0");
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.err.find("no model: pass --model or train one with ecml train"), std::string::npos) << o.err;
}

// `ecml bench` on a fresh clone: its own untrained models and procedural scene, one small query;
// the JSON carries the contract fields of the performance issue with sane values. Its "default"
// is ecml localize's: the dense model pooled with the shipped partner, each seen twice.
TEST(BenchCli, JsonHasTheContractFieldsOnItsOwnScene) {
  if (!fs::exists(Binary())) GTEST_SKIP() << Binary() << " not built";
  ecml::testing::TempDir dir;
  const Outcome o = EcmlCommand(dir, "bench", "--json --queries 1 --map-px 72 --heading-tolerance 1 "
                                              "--searches default,cascade,dense --rate-tiles 4 --threads 2 --no-progress");
  ASSERT_EQ(o.rc, 0) << o.err;
  const json j = json::parse(o.out);
  for (const char* field : {"pairs_per_s", "query_s", "agreement_with_exhaustive", "peak_rss_mb", "threads", "cpu",
                            "bound_pairs_per_s"})
    EXPECT_TRUE(j.contains(field)) << field << " missing in " << o.out;
  EXPECT_GT(j["pairs_per_s"]["fp32"].get<double>(), 0.0);
  EXPECT_GT(j["pairs_per_s"]["fast"].get<double>(), 0.0);
  EXPECT_GT(j["query_s"]["default"].get<double>(), 0.0);
  EXPECT_GT(j["query_s"]["dense"].get<double>(), 0.0);
  EXPECT_GT(j["query_s"]["cascade"].get<double>(), 0.0);
  EXPECT_GT(j["cascade_refine_pairs"].get<double>(), 0.0);
  EXPECT_EQ(j["default_refine_pairs"].get<double>(), 0.0);  // the default scores every pose densely
  if (fs::exists(fs::path(ECML_SOURCE_DIR) / "models" / "siamese-context96-v2.ecml")) {
    ASSERT_EQ(j["models"]["ensemble_with"].size(), 1u);
    EXPECT_EQ(fs::path(j["models"]["ensemble_with"][0].get<std::string>()).filename(), "siamese-context96-v2.ecml");
    EXPECT_EQ(j["models"]["test_time_turns"], 2);
  }
  EXPECT_TRUE(j["query_s"]["two_stage"].is_null());  // not asked for
  EXPECT_TRUE(j["exhaustive_estimated"].get<bool>());
  EXPECT_GT(j["query_s"]["exhaustive"].get<double>(), 0.0);  // estimated: grid size / rate
  EXPECT_EQ(j["grid_poses"].get<int>(), 9 * 9 * 3);
  EXPECT_GT(j["bound_pairs_per_s"].get<double>(), 0.0);
  // The bound is the fast precision's GEMM: bf16 only where it is native.
  EXPECT_EQ(j["gemm"]["dtype"], j["fast_precision"]);
  EXPECT_EQ(j["bf16_gemm_tflops"].is_null(), j["fast_precision"] == "fp32");
  EXPECT_NE(j["cpu_detail"].get<std::string>().find(j["cpu"].get<std::string>()), std::string::npos);
  EXPECT_GT(j["peak_rss_mb"].get<double>(), 10.0);
  EXPECT_EQ(j["threads"].get<int>(), 2);
  EXPECT_TRUE(j["query_s"]["ensemble"].is_null());  // no --ensemble-with
  // --ensemble-with: the proposal model pooled with a dense model file is timed as "ensemble".
  model::ModelSpec dense;
  dense.arch = "siamese";
  torch::manual_seed(4);
  const std::string member = dir.file("member.ecml");
  model::SaveModelFile(member, *model::CreateEnergyNet(dense, torch::kCPU));
  const Outcome e = EcmlCommand(dir, "bench", "--json --queries 1 --map-px 72 --heading-tolerance 1 --searches default "
                                              "--rate-tiles 2 --threads 1 --no-progress --test-time-turns 2 --ensemble-with " + member);
  ASSERT_EQ(e.rc, 0) << e.err;
  const json je = json::parse(e.out);
  EXPECT_GT(je["query_s"]["ensemble"].get<double>(), 0.0);
  EXPECT_EQ(je["query_s"]["ensemble"], je["query_s"]["default"]);  // the default pools the given models
  EXPECT_EQ(je["models"]["ensemble_with"], json::array({member}));
  EXPECT_EQ(je["models"]["test_time_turns"], 2);
  const Outcome bad = EcmlCommand(dir, "bench", "--searches nonsense --no-progress");
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.err.find("--searches: must be 'default', 'cascade', 'dense' or 'two-stage', got 'nonsense'"),
            std::string::npos)
      << bad.err;
}

}  // namespace
}  // namespace ecml::app
