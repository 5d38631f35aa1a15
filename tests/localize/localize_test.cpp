#include "ecml/localize/localize.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <set>
#include <tuple>

#include "ecml/core/error.h"
#include "ecml/model/energy_net.h"
#include "ecml/model/image_tensor.h"
#include "ecml/search/cascade.h"
#include "ecml/localize/ensemble.h"
#include "ecml/search/placed_pose.h"
#include "ecml/search/posterior.h"

namespace ecml::localize {

using namespace search;  // the torch-free search the models feed

namespace {

constexpr double kMpp = 1.83;
constexpr int kTile = 16;

/// A model with a known optimum: score = -mean squared difference between the BEV and the
/// tile's grey value, so the tile the BEV was cut from scores 0, the best possible.
class TemplateModel : public model::EnergyModel {
 public:
  torch::Tensor Score(const torch::Tensor& lidar, const torch::Tensor& sat) override {
    return -(lidar.select(1, 0) - sat.mean(1)).pow(2).mean({1, 2});
  }
  int tile_px() const override { return kTile; }
  int lidar_channels() const override { return 1; }
  torch::Device device() const override { return torch::kCPU; }
};

/// Another energy of the same tiles: score = minus the tile's mean grey, whatever the BEV (a model
/// that has learnt a map prior, "open ground", and nothing else); `tile` lets a test give it
/// another tile size.
class DarkTileModel : public model::EnergyModel {
 public:
  explicit DarkTileModel(int tile = kTile) : tile_(tile) {}
  torch::Tensor Score(const torch::Tensor& /*lidar*/, const torch::Tensor& sat) override {
    return -sat.mean({1, 2, 3});
  }
  int tile_px() const override { return tile_; }
  int lidar_channels() const override { return 1; }
  torch::Device device() const override { return torch::kCPU; }

 private:
  int tile_;
};

/// A map of random 4-7 px squares (1 = building, 0 = ground) in all three channels.
Image BlobMap(int w, int h, std::mt19937* rng) {
  Image img(3, h, w, 0.0f);
  std::uniform_int_distribution<int> size(4, 7), px(0, w - 1), py(0, h - 1);
  for (int i = 0; i < w * h / 60; ++i) {
    const int x0 = px(*rng), y0 = py(*rng), s = size(*rng);
    for (int y = y0; y < std::min(h, y0 + s); ++y)
      for (int x = x0; x < std::min(w, x0 + s); ++x)
        for (int c = 0; c < 3; ++c) img.at(c, y, x) = 1.0f;
  }
  return img;
}

/// The scan a vehicle at tile centre (cx, cy) with `heading_deg` sees of the map: a point 1 m
/// above the sensor at the centre of every building pixel, plus ground points below it.
PointCloud ScanOf(const Image& map, int cx, int cy, double heading_deg) {
  PointCloud cloud;
  const double c = std::cos(DegToRad(heading_deg)), s = std::sin(DegToRad(heading_deg));
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      const double east = (x + 0.5 - cx) * kMpp, north = -(y + 0.5 - cy) * kMpp;
      // Map frame (east, north) -> vehicle frame (forward, left): the inverse rotation.
      const float fx = static_cast<float>(c * east + s * north), fy = static_cast<float>(-s * east + c * north);
      cloud.points.push_back(Point{fx, fy, -1.7f, 0.0f});
      if (map.at(0, y, x) > 0.5f) cloud.points.push_back(Point{fx, fy, 1.0f, 0.0f});
    }
  return cloud;
}

bev::BevRenderer Renderer() {
  bev::BevOptions o;
  o.size_px = kTile;
  o.mpp = kMpp;
  return bev::BevRenderer(o);
}

struct Scene {
  geo::SatelliteMap map;
  PointCloud scan;
  int cx, cy;
  double heading_deg;
};

Scene MakeScene(std::uint32_t seed, const std::string& crs = "") {
  std::mt19937 rng(seed);
  Scene scene;
  Image img = BlobMap(56, 48, &rng);
  scene.cx = 19 + static_cast<int>(rng() % 18);
  scene.cy = 17 + static_cast<int>(rng() % 12);
  scene.heading_deg = 20.0 + static_cast<double>(rng() % 15) - 7.0;
  scene.scan = ScanOf(img, scene.cx, scene.cy, scene.heading_deg);
  scene.map = geo::SatelliteMap::FromImage(std::move(img), kMpp,
                                           geo::GeoTransform::NorthUp(500000.0, 4500000.0, kMpp), crs);
  return scene;
}

TEST(Localize, FindsTheTrueTileWithBothSearches) {
  torch::set_num_threads(1);
  TemplateModel model;
  const auto renderer = Renderer();
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const Scene scene = MakeScene(seed);
    for (SearchMethod method : {SearchMethod::kExhaustive, SearchMethod::kTwoStage}) {
      SearchOptions options;
      options.method = method;
      options.headings = HeadingRange{20.0, 10.0};
      const SearchResult r = Localize(model, renderer, scene.scan, scene.map, options);
      EXPECT_EQ(r.best.x_px, scene.cx) << "seed " << seed << " " << SearchMethodName(method);
      EXPECT_EQ(r.best.y_px, scene.cy) << "seed " << seed << " " << SearchMethodName(method);
      // A 16 px BEV cannot tell headings a few degrees apart (the same pixels light up): the
      // best is one of the exact matches (energy 0) near the true heading.
      EXPECT_NEAR(RadToDeg(r.best.heading_rad), scene.heading_deg, 5.0) << "seed " << seed;
      EXPECT_NEAR(r.energy, 0.0f, 1e-6);
      if (method == SearchMethod::kExhaustive) {
        EXPECT_EQ(r.pairs_scored, 41u * 33u * 21u);
      }
    }
  }
}

TEST(Localize, ScoreWindowEnergiesEqualCroppedTileEnergies) {
  TemplateModel model;
  const auto renderer = Renderer();
  const Scene scene = MakeScene(5);
  ModelPoseEnergy energy(model, renderer, scene.scan, scene.map, 7);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{20.0, 3.0});
  std::vector<GridPose> poses{grid.Pose(8, 8, 0), grid.Pose(48, 40, 3), grid.Pose(20, 30, 6),
                              grid.Pose(33, 9, 3), grid.Pose(8, 40, 1)};
  const std::vector<float> e = energy(poses);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Image bev = renderer.Render(scene.scan, DegToRad(poses[i].heading_deg));
    const Image tile = scene.map.Crop(poses[i].x_px, poses[i].y_px, kTile);
    double sq = 0;
    for (int y = 0; y < kTile; ++y)
      for (int x = 0; x < kTile; ++x) {
        const double grey = (tile.at(0, y, x) + tile.at(1, y, x) + tile.at(2, y, x)) / 3.0;
        sq += (bev.at(0, y, x) - grey) * (bev.at(0, y, x) - grey);
      }
    EXPECT_NEAR(e[i], sq / (kTile * kTile), 1e-6) << "pose " << i;
  }
}

// The window path (one window per heading group, top-left offsets) against the model's own
// Score on the tiles SatelliteMap::Crop cuts, with the real ECML-CT (random weights) whose
// ScoreWindow shares its first conv over the window.
TEST(Localize, EnergyNetWindowEnergiesEqualItsScoreOnCroppedTiles) {
  torch::manual_seed(3);
  auto net = model::CreateEnergyNet(model::ModelSpec{}, torch::kCPU);
  net->train(false);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  Image img(3, 90, 100);
  for (float& v : img.data) v = unit(rng);
  const auto map = geo::SatelliteMap::FromImage(std::move(img), kMpp, geo::GeoTransform::NorthUp(0, 0, kMpp), "");
  PointCloud scan;
  for (int i = 0; i < 3000; ++i) scan.points.push_back(Point{unit(rng) * 100 - 50, unit(rng) * 100 - 50, unit(rng) * 4 - 2, 0});
  const bev::BevRenderer renderer(model::BevOptionsFor(net->spec()));
  ModelPoseEnergy energy(*net, renderer, scan, map, 2);
  const PoseGrid grid(map.width(), map.height(), 64, HeadingRange{-30.0, 10.0});
  const std::vector<GridPose> poses{grid.Pose(32, 32, 0), grid.Pose(68, 58, 0), grid.Pose(50, 40, 0),
                                    grid.Pose(40, 50, 7), grid.Pose(33, 57, 7)};
  const std::vector<float> e = energy(poses);
  EXPECT_GT(*std::max_element(e.begin(), e.end()) - *std::min_element(e.begin(), e.end()), 1e-3);
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto bev = model::ImageToTensor(renderer.Render(scan, DegToRad(poses[i].heading_deg))).unsqueeze(0);
    const auto tile = model::ImageToTensor(map.Crop(poses[i].x_px, poses[i].y_px, 64)).unsqueeze(0);
    EXPECT_NEAR(e[i], -net->Score(bev, tile).item<float>(), 1e-4) << "pose " << i;
  }
}

TEST(Localize, OutputFramesAgreeWithTheSimulatedTruth) {
  TemplateModel model;
  const auto renderer = Renderer();
  const Scene scene = MakeScene(11, "EPSG:32632");
  SearchOptions options;
  options.headings = HeadingRange{20.0, 10.0};
  const SearchResult r = Localize(model, renderer, scene.scan, scene.map, options);
  const PlacedPose placed = PlacePose(scene.map, r.best.x_px, r.best.y_px, RadToDeg(r.best.heading_rad));
  // The truth in the CRS: the grid is north-up from (500000, 4500000) at kMpp.
  const EastNorth truth{500000.0 + scene.cx * kMpp, 4500000.0 - scene.cy * kMpp};
  ASSERT_TRUE(placed.crs && placed.lat_lon);
  EXPECT_NEAR(placed.crs->easting, truth.easting, 1e-6);
  EXPECT_NEAR(placed.crs->northing, truth.northing, 1e-6);
  EXPECT_NEAR(PositionErrorM(scene.map, placed.working_px, truth), 0.0, 1e-6);
  EXPECT_DOUBLE_EQ(placed.source_px.x, scene.cx);  // FromImage: the source grid is the map's
  EXPECT_NEAR(placed.heading_deg, scene.heading_deg, 5.0);
  // UTM 32N: 1 m north ~ 1 / 111 km of latitude; easting 500 km is the 9 deg E meridian.
  const LatLon origin = scene.map.PixelToLatLon(PixelXY{0, 0});
  EXPECT_NEAR(origin.lon, 9.0, 1e-9);
  EXPECT_NEAR(origin.lat, 40.65, 0.05);
  EXPECT_NEAR((origin.lat - placed.lat_lon->lat) * 111000.0, scene.cy * kMpp, 0.5);
  EXPECT_NEAR((placed.lat_lon->lon - origin.lon) * 111320.0 * std::cos(DegToRad(origin.lat)), scene.cx * kMpp, 0.5);
  // Round trip lat/lon -> pixel.
  const PixelXY back = scene.map.LatLonToPixel(*placed.lat_lon);
  EXPECT_NEAR(back.x, scene.cx, 1e-6);
  EXPECT_NEAR(back.y, scene.cy, 1e-6);
  // A wrong heading wraps into (-180, 180].
  EXPECT_DOUBLE_EQ(PlacePose(scene.map, 0, 0, 350.0).heading_deg, -10.0);
}

TEST(Localize, PosteriorOfTheTemplateModelIsConfident) {
  TemplateModel model;
  const auto renderer = Renderer();
  const Scene scene = MakeScene(4);
  SearchOptions options;
  options.method = SearchMethod::kExhaustive;
  options.headings = HeadingRange{20.0, 10.0};
  const SearchResult r = Localize(model, renderer, scene.scan, scene.map, options);
  PosteriorOptions po;
  po.confidence_heading_deg = 6.0;  // headings a few degrees apart give the same 16 px BEV
  const Posterior post = ComputePosterior(r, kMpp, 0.005, po);
  EXPECT_GT(post.confidence, 0.9);
  ASSERT_FALSE(post.hypotheses.empty());
  EXPECT_EQ(post.hypotheses[0].x_px, scene.cx);
}

TEST(Localize, MapSmallerThanOneTileIsAnError) {
  TemplateModel model;
  const auto map = geo::SatelliteMap::FromImage(Image(3, 15, 40, 0.5f), kMpp, geo::GeoTransform::NorthUp(0, 0, kMpp), "");
  PointCloud scan;
  scan.points.push_back(Point{1, 1, 1, 0});
  try {
    Localize(model, Renderer(), scan, map, SearchOptions{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "map (in memory): 40 x 15 px at 1.83 m/px is smaller than one 16 x 16 px tile (29.28 m)");
  }
}

TEST(Localize, ScanWithoutPointsAboveTheThresholdIsAnError) {
  TemplateModel model;
  const Scene scene = MakeScene(1);
  PointCloud ground;
  ground.points.push_back(Point{1, 1, -1.7f, 0});
  try {
    Localize(model, Renderer(), ground, scene.map, SearchOptions{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no points above the height threshold"), std::string::npos) << e.what();
  }
}

TEST(Localize, ResolutionMismatchIsAnError) {
  TemplateModel model;
  const Scene scene = MakeScene(1);
  bev::BevOptions o;
  o.size_px = kTile;
  o.mpp = 0.5;
  try {
    Localize(model, bev::BevRenderer(o), scene.scan, scene.map, SearchOptions{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "map (in memory): 1.83 m/px, but the model works at 0.5 m/px");
  }
}

/// Every heading of `grid` at every `step_x`-th column and `step_y`-th row, heading by heading.
std::vector<GridPose> EveryNthPose(const PoseGrid& grid, int step_x, int step_y) {
  std::vector<GridPose> poses;
  for (int h = 0; h < grid.num_headings(); ++h)
    for (int y = grid.y_min(); y <= grid.y_max(); y += step_y)
      for (int x = grid.x_min(); x <= grid.x_max(); x += step_x) poses.push_back(grid.Pose(x, y, h));
  return poses;
}

/// An untrained dense siamese (eval mode) over the tests' tiles, its BEV `bev_px` (0: the tile).
std::shared_ptr<model::EnergyNet> UntrainedSiamese(std::uint64_t seed, int bev_px = 0) {
  model::ModelSpec spec;
  spec.arch = "siamese";
  spec.tile_px = kTile;
  spec.mpp = kMpp;
  spec.bev_px = bev_px;
  torch::manual_seed(seed);
  auto net = model::CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  return net;
}

/// Passes everything to a net and counts its lidar-tower passes for turned templates.
class CountingTemplates : public model::EnergyModel {
 public:
  explicit CountingTemplates(model::EnergyNet& net) : net_(net) {}
  torch::Tensor Score(const torch::Tensor& l, const torch::Tensor& s) override { return net_.Score(l, s); }
  bool dense() const override { return true; }
  torch::Tensor MapFeatures(const torch::Tensor& map) override { return net_.MapFeatures(map); }
  torch::Tensor ScoreAllPositions(const torch::Tensor& l, const torch::Tensor& f) override {
    return net_.ScoreAllPositions(l, f);
  }
  double template_turn_deg() const override { return net_.template_turn_deg(); }
  torch::Tensor TurnableTemplate(const torch::Tensor& lidar) override {
    ++tower_passes;
    return net_.TurnableTemplate(lidar);
  }
  torch::Tensor ScoreTurnedTemplate(const torch::Tensor& t, const std::vector<double>& turns,
                                    const torch::Tensor& f) override {
    return net_.ScoreTurnedTemplate(t, turns, f);
  }
  int tile_px() const override { return net_.tile_px(); }
  int lidar_px() const override { return net_.lidar_px(); }
  int lidar_channels() const override { return net_.lidar_channels(); }
  torch::Device device() const override { return net_.device(); }
  int tower_passes = 0;

 private:
  model::EnergyNet& net_;
};

// With template turns up to R, each heading is scored from the BEV at the nearest multiple of
// 2 R degrees: one render and one tower pass per anchor; at an anchor the energy is the exact one.
TEST(TemplateTurn, HeadingsShareTheirAnchorsBevAndAnchorsScoreExactly) {
  EXPECT_DOUBLE_EQ(ModelPoseEnergy::TemplateAnchor(10.0, 2.0), 12.0);  // 10 / 4 = 2.5 rounds away from 0
  EXPECT_DOUBLE_EQ(ModelPoseEnergy::TemplateAnchor(13.9, 2.0), 12.0);
  EXPECT_DOUBLE_EQ(ModelPoseEnergy::TemplateAnchor(-5.0, 2.0), -4.0);
  EXPECT_DOUBLE_EQ(ModelPoseEnergy::TemplateAnchor(37.3, 5.0), 40.0);
  auto net = UntrainedSiamese(8);
  const auto renderer = Renderer();
  const Scene scene = MakeScene(13);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{15.0, 5.0});  // 10..20 deg
  const std::vector<GridPose> poses = EveryNthPose(grid, 2, 3);
  ASSERT_EQ(grid.num_headings(), 11);
  int renders = 0;
  const auto counted = [&](double heading_deg) {
    ++renders;
    return model::ImageToTensor(renderer.Render(scene.scan, DegToRad(heading_deg)));
  };
  const torch::Tensor rgb = model::ImageToTensor(scene.map.rgb());
  ModelPoseEnergy exact_energy(*net, renderer, scene.scan, rgb, 64, counted);
  const std::vector<float> exact = exact_energy(poses);
  EXPECT_EQ(renders, 11);
  net->set_template_turn_deg(2.0);
  renders = 0;
  CountingTemplates counting(*net);
  ModelPoseEnergy turned_energy(counting, renderer, scene.scan, rgb, 64, counted);
  // A search scores its poses in chunks: here one heading's poses per call, in a shuffled order.
  std::vector<float> turned(poses.size());
  const std::size_t per_heading = poses.size() / 11;
  for (int h : {5, 0, 10, 3, 7, 1, 9, 2, 8, 4, 6}) {
    const std::vector<GridPose> chunk(poses.begin() + h * per_heading, poses.begin() + (h + 1) * per_heading);
    const std::vector<float> e = turned_energy(chunk);
    std::copy(e.begin(), e.end(), turned.begin() + h * per_heading);
  }
  EXPECT_EQ(renders, 3);  // anchors 12, 16 and 20 deg
  EXPECT_EQ(counting.tower_passes, 3);  // each anchor's template kept across the calls
  ASSERT_EQ(turned.size(), exact.size());
  int at_anchor = 0, differ = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const double h = poses[i].heading_deg;
    if (h == ModelPoseEnergy::TemplateAnchor(h, 2.0)) {
      ++at_anchor;
      EXPECT_NEAR(turned[i], exact[i], 1e-5f * (1.0f + std::abs(exact[i]))) << "pose " << i;
    } else {
      differ += std::abs(turned[i] - exact[i]) > 1e-6f;
    }
  }
  EXPECT_GT(at_anchor, 0);
  EXPECT_GT(differ, 0);  // elsewhere the scores are the turned template's, not a heading's own BEV
  // DenseScores of a heading not asked before goes through its anchor too (no new render).
  const int before = renders;
  turned_energy.DenseScores(13.5);
  EXPECT_EQ(renders, before);
  net->set_template_turn_deg(0.0);
}

// A large map's query need not keep every heading's dense scores: with a cache too small for
// two headings, each call keeps its own headings, the older ones go, and a heading asked again is
// scored again to the very same energies (one more tower pass per anchor asked again).
TEST(TemplateTurn, ADenseCacheTooSmallForTwoHeadingsGivesTheSameEnergies) {
  auto net = UntrainedSiamese(8);
  net->set_template_turn_deg(2.0);
  const auto renderer = Renderer();
  const Scene scene = MakeScene(14);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{15.0, 5.0});  // 10..20 deg
  const std::vector<GridPose> poses = EveryNthPose(grid, 2, 3);
  const torch::Tensor rgb = model::ImageToTensor(scene.map.rgb());
  CountingTemplates kept_all(*net), kept_one(*net);
  ModelPoseEnergy roomy(kept_all, renderer, scene.scan, rgb, 64);
  ModelPoseEnergy tight(kept_one, renderer, scene.scan, rgb, 64);
  tight.set_dense_cache_bytes(1);
  const std::size_t per_heading = poses.size() / 11;
  const auto by_heading = [&](ModelPoseEnergy& energy, std::initializer_list<int> order) {
    std::vector<float> out(poses.size());
    for (int h : order) {
      const std::vector<GridPose> chunk(poses.begin() + h * per_heading, poses.begin() + (h + 1) * per_heading);
      const std::vector<float> e = energy(chunk);
      std::copy(e.begin(), e.end(), out.begin() + h * per_heading);
    }
    return out;
  };
  const std::vector<float> all_in_one = roomy(poses);  // 11 headings in one call: all kept while it runs
  EXPECT_EQ(kept_all.tower_passes, 3);
  const std::vector<float> first = by_heading(tight, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  const std::vector<float> again = by_heading(tight, {10, 0, 5});
  EXPECT_EQ(kept_one.tower_passes, 3);  // the anchors' templates stay: only the scores are dropped
  for (std::size_t i = 0; i < poses.size(); ++i)
    EXPECT_NEAR(first[i], all_in_one[i], 1e-6f * (1.0f + std::abs(all_in_one[i]))) << "pose " << i;
  for (int h : {10, 0, 5})
    for (std::size_t i = h * per_heading; i < (h + 1) * per_heading; ++i) EXPECT_EQ(again[i], first[i]) << "pose " << i;
  EXPECT_EQ(tight.DenseScores(10.0).numel(), tight.DenseScores(20.0).numel());
  net->set_template_turn_deg(0.0);
}

// A finished query's map leaves nothing behind in the model: its spectrum goes with the energy,
// not at the next query (on a 768-px map that is 80 MB a view).
TEST(DenseEnergy, AFinishedQueryLeavesNoSpectrumInTheModel) {
  auto net = UntrainedSiamese(8);
  const auto renderer = Renderer();
  const Scene scene = MakeScene(15);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{15.0, 1.0});
  {
    ModelPoseEnergy energy(*net, renderer, scene.scan, scene.map, 64);
    energy(EveryNthPose(grid, 3, 3));
    EXPECT_EQ(net->kept_spectra(), 1u);
  }
  EXPECT_EQ(net->kept_spectra(), 0u);
}

TEST(Ensemble, PooledEnergyIsTheMeanOfEachMembersEnergyOverItsTemperature) {
  TemplateModel match;
  DarkTileModel dark;
  const auto renderer = Renderer();
  const Scene scene = MakeScene(6);
  const std::vector<EnsembleMember> members{{&match, &renderer, 0.5, "match"}, {&dark, &renderer, 2.0, "dark"}};
  EnsemblePoseEnergy pooled(members, scene.scan, scene.map, 5);
  ModelPoseEnergy e_match(match, renderer, scene.scan, scene.map, 5), e_dark(dark, renderer, scene.scan, scene.map, 5);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{20.0, 2.0});
  const std::vector<GridPose> poses{grid.Pose(8, 8, 0), grid.Pose(48, 40, 2), grid.Pose(scene.cx, scene.cy, 1),
                                    grid.Pose(30, 12, 4)};
  const std::vector<float> p = pooled(poses), a = e_match(poses), b = e_dark(poses);
  ASSERT_EQ(p.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i)
    EXPECT_NEAR(p[i], (a[i] / 0.5 + b[i] / 2.0) / 2.0, 1e-6) << "pose " << i;
  EXPECT_GT(std::abs(b[0] - b[1]) + std::abs(b[1] - b[3]), 1e-3);  // the second member is not constant
}

TEST(Ensemble, ACoolerMatchingMemberOutweighsAMapPrior) {
  torch::set_num_threads(1);
  TemplateModel match;
  DarkTileModel dark;
  const auto renderer = Renderer();
  for (std::uint32_t seed : {1u, 2u}) {
    const Scene scene = MakeScene(seed);
    SearchOptions options;
    options.method = SearchMethod::kExhaustive;
    options.headings = HeadingRange{20.0, 10.0};
    // The map prior alone picks the darkest tile; pooled with the matching model at a far lower
    // temperature, the true tile wins.
    const SearchResult prior = LocalizeEnsemble({{&dark, &renderer, 1.0, "dark"}}, scene.scan, scene.map, options);
    EXPECT_FALSE(prior.best.x_px == scene.cx && prior.best.y_px == scene.cy) << "seed " << seed;
    const SearchResult r = LocalizeEnsemble({{&match, &renderer, 0.001, "match"}, {&dark, &renderer, 1.0, "dark"}},
                                            scene.scan, scene.map, options);
    EXPECT_EQ(r.best.x_px, scene.cx) << "seed " << seed;
    EXPECT_EQ(r.best.y_px, scene.cy) << "seed " << seed;
    EXPECT_EQ(r.pairs_scored, 41u * 33u * 21u);
  }
}

TEST(Ensemble, MembersOfAnotherTileSizeOrWithoutATemperatureAreRefusedByName) {
  TemplateModel match;
  DarkTileModel other_tile(kTile + 8);
  const auto renderer = Renderer();
  const auto refused = [](const std::vector<EnsembleMember>& members, const std::string& needle) {
    try {
      CheckEnsembleMembers(members);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted; expected an error naming " << needle;
  };
  refused({{&match, &renderer, 1.0, "a.ecml"}, {&other_tile, &renderer, 1.0, "b.ecml"}}, "b.ecml: its tiles (24 px");
  refused({{&match, &renderer, 0.0, "cold.ecml"}}, "cold.ecml: temperature 0");
  refused({}, "at least one model");
  DarkTileModel odd(kTile + 1);
  refused({{&odd, &renderer, 1.0, "odd.ecml", 1}}, "odd.ecml: turned or mirrored views need an even tile size");
  EXPECT_NO_THROW(CheckEnsembleMembers({{&match, &renderer, 1.0, "a.ecml"}, {&match, &renderer, 3.0, "c.ecml"}}));
}

TEST(Ensemble, TurnedAndMirroredViewsOfAnInvariantEnergyScoreEveryPoseAlike) {
  // The template energy compares BEV and tile pixel by pixel: turning both the map and the scan's
  // heading by quarter turns must leave every pose's energy unchanged, which pins the pose mapping.
  TemplateModel match;
  const auto renderer = Renderer();
  const Scene scene = MakeScene(7);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 3.0});
  const std::vector<GridPose> poses = EveryNthPose(grid, 3, 2);
  ModelPoseEnergy plain(match, renderer, scene.scan, scene.map, 9);
  const std::vector<float> e0 = plain(poses);
  for (bool mirrored : {false, true})
    for (int turns = mirrored ? 0 : 1; turns <= 3; ++turns) {
      EnsemblePoseEnergy turned({{&match, &renderer, 1.0, "turned", turns, mirrored}}, scene.scan, scene.map, 9);
      const std::vector<float> e = turned(poses);
      int differ = 0;
      for (std::size_t i = 0; i < poses.size(); ++i) differ += std::abs(e[i] - e0[i]) > 1e-5f;
      EXPECT_EQ(differ, 0) << turns << " quarter turns, mirrored " << mirrored << ", " << poses.size() << " poses";
    }
  // The truth is still the best pose with all four views pooled.
  SearchOptions options;
  options.method = SearchMethod::kExhaustive;
  options.headings = HeadingRange{scene.heading_deg, 2.0};
  const SearchResult r =
      LocalizeEnsemble(WithQuarterTurns(WithMirror({{&match, &renderer, 1.0, "match"}}), 4), scene.scan, scene.map,
                       options);
  EXPECT_EQ(r.best.x_px, scene.cx);
  EXPECT_EQ(r.best.y_px, scene.cy);
}

TEST(Ensemble, ViewsShareOneRenderPerHeadingAndDrawWhatTheTurnedScanDraws) {
  const auto renderer = Renderer();
  const Scene scene = MakeScene(11);
  TemplateModel match;
  const EnsembleMember plain{&match, &renderer, 1.0, "plain"};
  PointCloud mirrored_scan = scene.scan;
  for (Point& p : mirrored_scan.points) p.y = -p.y;
  SharedBevs bevs(scene.scan);
  for (const EnsembleMember& view : WithQuarterTurns(WithMirror({plain}), 4)) {
    // The view's heading for the scan's heading h: 180 - h when mirrored, then + 90 per turn.
    const double view_heading = (view.mirrored ? 180.0 - scene.heading_deg : scene.heading_deg) + 90.0 * view.quarter_turns;
    const torch::Tensor shared = bevs.ViewBev(view, view_heading);
    const torch::Tensor fresh = model::ImageToTensor(
        renderer.Render(view.mirrored ? mirrored_scan : scene.scan, DegToRad(view_heading)));
    ASSERT_EQ(shared.sizes(), fresh.sizes());
    // Equal but for points on a pixel edge (a rounding of the rotation either side of it).
    const double differ = (shared - fresh).abs().gt(0.5).sum().item<double>() / static_cast<double>(fresh.numel());
    EXPECT_LT(differ, 0.03) << view.quarter_turns << " quarter turns, mirrored " << view.mirrored;
    EXPECT_GT(fresh.sum().item<double>(), 10.0);
  }
  EXPECT_EQ(bevs.renders(), 1);  // all eight views of one heading drawn from one render
  // The pooled energy of all eight views over 5 headings: 5 renders (and the one at heading 0
  // that checks the scan), not 8 x 5.
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 2.0});
  std::vector<GridPose> poses;
  for (int h = 0; h < grid.num_headings(); ++h) poses.push_back(grid.Pose(scene.cx, scene.cy, h));
  EnsemblePoseEnergy energy(WithQuarterTurns(WithMirror({plain}), 4), scene.scan, scene.map, 9);
  energy(poses);
  EXPECT_EQ(energy.bev_renders(), grid.num_headings() + 1);
}

/// A model that fails while scoring: what a worker thread must hand back to the caller.
class BrokenModel : public TemplateModel {
 public:
  torch::Tensor Score(const torch::Tensor&, const torch::Tensor&) override { Fail("broken.ecml: scoring failed"); }
};

// The exhaustive search of dense members goes view by view (each view's features released when
// its headings are done): the same energies as heading by heading, the same best pose.
/// Two untrained dense nets, one with a tile BEV and one with context, each at two quarter turns,
/// mirrored too: eight views.
struct TwoNetViews {
  TwoNetViews(std::uint64_t seed, bool turn_tile_templates)
      : tile_net(UntrainedSiamese(seed)), context_net(UntrainedSiamese(seed + 1, kTile + 8)) {
    (turn_tile_templates ? tile_net : context_net)->set_template_turn_deg(1.0);
    ensemble.Add(*tile_net, "tile.ecml");
    ensemble.Add(*context_net, "context.ecml");
    members = ensemble.Views(2, true);
  }
  ~TwoNetViews() {
    tile_net->set_template_turn_deg(0.0);
    context_net->set_template_turn_deg(0.0);
  }
  std::shared_ptr<model::EnergyNet> tile_net, context_net;
  Ensemble ensemble;
  std::vector<EnsembleMember> members;
};

TEST(Ensemble, ViewByViewGivesTheEnergiesOfHeadingByHeading) {
  const TwoNetViews nets(5, true);
  const std::vector<EnsembleMember>& members = nets.members;
  auto& tile_net = nets.tile_net;
  auto& context_net = nets.context_net;
  ASSERT_EQ(members.size(), 8u);
  const Scene scene = MakeScene(16);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 3.0});
  SearchOptions options;
  options.method = SearchMethod::kExhaustive;
  options.headings = HeadingRange{scene.heading_deg, 3.0};
  torch::set_num_threads(2);
  SearchResult reference;
  {
    EnsemblePoseEnergy by_heading(members, scene.scan, scene.map, 64);
    reference = SearchEnergies([&](const std::vector<GridPose>& p) { return by_heading(p); }, grid, options);
  }
  EnsemblePoseEnergy by_view(members, scene.scan, scene.map, 64);
  std::size_t last_done = 0, calls = 0;
  const std::vector<float> volume = by_view.ScoreGrid(grid, [&](std::size_t done, std::size_t total) {
    EXPECT_EQ(total, grid.size());
    EXPECT_GE(done, last_done);
    last_done = done;
    ++calls;
  });
  EXPECT_EQ(last_done, grid.size());
  EXPECT_EQ(calls, members.size() * static_cast<std::size_t>(grid.num_headings()));
  EXPECT_EQ(tile_net->kept_spectra(), 0u);  // every view's spectrum went with its view
  EXPECT_EQ(context_net->kept_spectra(), 0u);
  ASSERT_EQ(volume.size(), reference.scored.size());
  for (std::size_t i = 0; i < volume.size(); ++i) {
    const ScoredPose& s = reference.scored[i];
    ASSERT_EQ(grid.Key(s.x_px, s.y_px, static_cast<int>(std::lround(s.heading_deg - grid.HeadingDeg(0)))), i);
    EXPECT_NEAR(volume[i], s.energy, 1e-6f * (1.0f + std::abs(s.energy))) << "pose " << i;
  }
  const SearchResult r = LocalizeEnsemble(members, scene.scan, scene.map, options);
  EXPECT_EQ(r.best.x_px, reference.best.x_px);
  EXPECT_EQ(r.best.y_px, reference.best.y_px);
  EXPECT_DOUBLE_EQ(r.best.heading_rad, reference.best.heading_rad);
  EXPECT_EQ(r.pairs_scored, grid.size());
}

// A heading step of 3 scores every third heading (and a range's last) as step 1 does, and the
// headings between are interpolated linearly between their scored neighbours; around the whole
// circle, 358 and 359 lie between 357 and 0.
TEST(Ensemble, AHeadingStepInterpolatesTheHeadingsBetweenTheScoredOnes) {
  const TwoNetViews nets(5, true);
  const Scene scene = MakeScene(16);
  torch::set_num_threads(2);
  const auto check = [&](const std::vector<EnsembleMember>& members, const PoseGrid& grid) {
    EnsemblePoseEnergy every(members, scene.scan, scene.map, 64), stepped(members, scene.scan, scene.map, 64);
    const std::vector<float> exact = every.ScoreGrid(grid);
    const std::vector<float> three = stepped.ScoreGrid(grid, {}, 3);
    ASSERT_EQ(three.size(), exact.size());
    const std::size_t positions = static_cast<std::size_t>(grid.num_x()) * grid.num_y();
    const int nh = grid.num_headings();
    const int last = grid.circular() ? nh - nh % 3 : nh - 1;  // the scored heading after the final third
    const auto at = [&](const std::vector<float>& e, int h, std::size_t i) {
      return e[static_cast<std::size_t>(h % nh) * positions + i];
    };
    for (int h = 0; h < nh; ++h) {
      const int a = h - h % 3, b = std::min(a + 3, last);
      for (std::size_t i = 0; i < positions; ++i) {
        if (h == a || (h == nh - 1 && !grid.circular())) {
          ASSERT_FLOAT_EQ(at(three, h, i), at(exact, h, i)) << "heading " << h;
        } else {
          const float t = static_cast<float>(h - a) / static_cast<float>(b - a);
          const float want = at(exact, a, i) + t * (at(exact, b, i) - at(exact, a, i));
          ASSERT_NEAR(at(three, h, i), want, 1e-5f * (1.0f + std::abs(want))) << "heading " << h;
        }
      }
    }
  };
  // 9 headings: 0, 3, 6 and the last, 8, scored; 7 between 6 and 8.
  check(nets.members, PoseGrid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 4.0}));
  // The whole circle, one view: 360 = 3 x 120, so 358 and 359 lie between 357 and 0.
  check({nets.members.front()}, PoseGrid(scene.map.width(), scene.map.height(), kTile, HeadingRange{std::nullopt, 180.0}));
}

/// A scene on a map large enough for windows whose crops end inside it (the towers see 15 px).
Scene MakeLargeScene(std::uint32_t seed) {
  std::mt19937 rng(seed);
  Scene scene;
  Image img = BlobMap(150, 120, &rng);
  scene.cx = 60;
  scene.cy = 50;
  scene.heading_deg = 24.0;
  scene.scan = ScanOf(img, scene.cx, scene.cy, scene.heading_deg);
  scene.map = geo::SatelliteMap::FromImage(std::move(img), kMpp, geo::GeoTransform::NorthUp(500000.0, 4500000.0, kMpp), "");
  return scene;
}

// A large map is scored window by window, each window over its own crop of the map with the
// margin the features see: the energies of the whole map at once, for turned and mirrored views,
// a tile BEV and one with context, windows at the map's edges and inside it, with and without an ROI.
TEST(Ensemble, WindowsGiveTheEnergiesOfTheWholeMap) {
  const TwoNetViews nets(15, false);
  const std::vector<EnsembleMember>& members = nets.members;
  const Scene scene = MakeLargeScene(5);
  torch::set_num_threads(2);
  for (const std::optional<RegionPx> roi : {std::optional<RegionPx>{}, std::optional<RegionPx>{RegionPx{30, 12, 101, 77}}}) {
    const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 2.0}, roi);
    EnsemblePoseEnergy whole(members, scene.scan, scene.map, 64);
    const std::vector<float> reference = whole.ScoreGrid(grid);
    EnsemblePoseEnergy windowed(members, scene.scan, scene.map, 64);
    const int window = 23;
    const int expected_windows = ((grid.num_x() + window - 1) / window) * ((grid.num_y() + window - 1) / window);
    EXPECT_EQ(windowed.Windows(grid, window), expected_windows);
    EXPECT_GE(expected_windows, 6);
    EXPECT_EQ(windowed.Windows(grid, 0), 1);
    std::vector<float> volume(grid.size(), std::numeric_limits<float>::quiet_NaN());
    std::size_t visits = 0, last_done = 0;
    windowed.ScoreWindows(
        grid, window,
        [&](int h, int x0, int y0, int w, int rows, const float* e) {
          ++visits;
          for (int j = 0; j < rows; ++j)
            for (int i = 0; i < w; ++i) {
              float& v = volume[grid.Key(x0 + i, y0 + j, h)];
              EXPECT_TRUE(std::isnan(v)) << "pose visited twice";
              v = e[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i)];
            }
        },
        [&](std::size_t done, std::size_t total) {
          EXPECT_EQ(total, grid.size());
          EXPECT_GE(done, last_done);
          last_done = done;
        });
    EXPECT_EQ(visits, static_cast<std::size_t>(expected_windows * grid.num_headings()));
    EXPECT_EQ(last_done, grid.size());
    float spread = 0.0f;
    for (std::size_t i = 0; i < volume.size(); ++i) {
      ASSERT_FALSE(std::isnan(volume[i])) << "pose " << i << " never visited";
      EXPECT_NEAR(volume[i], reference[i], 1e-4f * (1.0f + std::abs(reference[i]))) << "pose " << i;
      spread = std::max(spread, std::abs(reference[i] - reference[0]));
    }
    EXPECT_GT(spread, 1e-3f);
  }
  EXPECT_EQ(nets.tile_net->kept_spectra(), 0u);
  EXPECT_EQ(nets.context_net->kept_spectra(), 0u);
}

// A grid of more poses than max_kept_poses, scored in windows: the same best pose as the search
// that keeps every pose; `scored` holds the lowest energies, and the posterior's moments and
// entropy, summed over every pose, are those of the whole posterior.
TEST(Ensemble, ALargeGridKeepsItsLowestEnergiesAndSumsTheRest) {
  auto tile_net = UntrainedSiamese(17);
  Ensemble ensemble;
  ensemble.Add(*tile_net, "tile.ecml");
  const std::vector<EnsembleMember> members = ensemble.Views(1, true);
  const Scene scene = MakeLargeScene(4);
  SearchOptions all;
  all.method = SearchMethod::kExhaustive;
  all.headings = HeadingRange{scene.heading_deg, 2.0};
  all.max_kept_poses = 0;
  all.window_positions = 0;
  const SearchResult reference = LocalizeEnsemble(members, scene.scan, scene.map, all);
  ASSERT_FALSE(reference.sums);
  SearchOptions bounded = all;
  bounded.max_kept_poses = 3000;
  bounded.window_positions = 40;
  bounded.posterior_temperature = 0.05;
  const SearchResult r = LocalizeEnsemble(members, scene.scan, scene.map, bounded);
  ASSERT_TRUE(r.sums);
  EXPECT_EQ(r.scored.size(), 3000u);
  EXPECT_EQ(r.pairs_scored, reference.scored.size());
  EXPECT_EQ(r.grid_size, reference.grid_size);
  EXPECT_EQ(r.best.x_px, reference.best.x_px);
  EXPECT_EQ(r.best.y_px, reference.best.y_px);
  EXPECT_DOUBLE_EQ(r.best.heading_rad, reference.best.heading_rad);
  EXPECT_NEAR(r.energy, reference.energy, 1e-4f * (1.0f + std::abs(reference.energy)));
  // The kept poses are the 3,000 lowest (up to the windows' rounding), in grid order.
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, all.headings);
  const auto KeyOf = [&grid](const ScoredPose& s) {
    return grid.Key(s.x_px, s.y_px, static_cast<int>(std::lround(s.heading_deg - grid.HeadingDeg(0))));
  };
  std::vector<float> energies;
  for (const ScoredPose& s : reference.scored) energies.push_back(s.energy);
  std::nth_element(energies.begin(), energies.begin() + 2999, energies.end());
  const float cut = energies[2999];
  for (std::size_t i = 0; i < r.scored.size(); ++i) {
    EXPECT_LE(r.scored[i].energy, cut + 1e-4f * (1.0f + std::abs(cut)));
    if (i) {
      EXPECT_LT(KeyOf(r.scored[i - 1]), KeyOf(r.scored[i])) << "pose " << i;
    }
  }
  const Posterior a = ComputePosterior(reference, kMpp, 0.05), b = ComputePosterior(r, kMpp, 0.05);
  EXPECT_DOUBLE_EQ(a.kept_mass, 1.0);
  EXPECT_LT(b.kept_mass, 1.0);
  EXPECT_GT(b.kept_mass, 0.0);
  EXPECT_NEAR(b.mean_x_px, a.mean_x_px, 1e-3);
  EXPECT_NEAR(b.mean_y_px, a.mean_y_px, 1e-3);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(b.covariance_m2[k], a.covariance_m2[k], 1e-3 * (1.0 + std::abs(a.covariance_m2[k])));
  EXPECT_NEAR(b.entropy, a.entropy, 1e-4 * (1.0 + a.entropy));
  EXPECT_NEAR(b.heading_std_deg, a.heading_std_deg, 1e-3 * (1.0 + a.heading_std_deg));
  // Over the kept poses: short of the whole by at most the mass left out.
  EXPECT_LE(b.confidence, a.confidence + 1e-5);
  EXPECT_GE(b.confidence, a.confidence - (1.0 - b.kept_mass) - 1e-5);
  ASSERT_FALSE(b.hypotheses.empty());
  EXPECT_EQ(b.hypotheses[0].x_px, a.hypotheses[0].x_px);
  EXPECT_EQ(b.hypotheses[0].y_px, a.hypotheses[0].y_px);
  // The posterior asked at another temperature than the one summed: an error that says so.
  try {
    ComputePosterior(r, kMpp, 1.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("posterior_temperature"), std::string::npos) << e.what();
  }
}

// The cascade on a large map: its dense proposals scored window by window, the proposal posterior
// summed as they come with only the lowest energies kept. The same proposals and best pose as
// the cascade over the whole map at once; the coverage and the confidence short by at most the
// proposal mass left out.
TEST(Cascade, WindowedProposalsGiveTheCascadeOfTheWholeMap) {
  auto proposal = UntrainedSiamese(21);
  const bev::BevRenderer proposal_renderer(model::BevOptionsFor(proposal->spec()));
  TemplateModel scorer;
  const auto scorer_renderer = Renderer();
  const Scene scene = MakeLargeScene(4);
  SearchOptions whole;
  whole.headings = HeadingRange{scene.heading_deg, 2.0};
  whole.max_kept_poses = 0;
  whole.window_positions = 0;
  CascadeOptions c;
  c.proposal_temperature = 0.05;
  const CascadeResult a =
      LocalizeCascade(*proposal, proposal_renderer, scorer, scorer_renderer, scene.scan, scene.map, whole, c);
  SearchOptions windowed = whole;
  windowed.max_kept_poses = 4000;
  windowed.window_positions = 30;
  const CascadeResult b =
      LocalizeCascade(*proposal, proposal_renderer, scorer, scorer_renderer, scene.scan, scene.map, windowed, c);
  ASSERT_EQ(a.proposed.size(), a.result.grid_size);
  EXPECT_EQ(b.proposed.size(), 4000u);
  ASSERT_TRUE(b.proposed_sums);
  EXPECT_EQ(b.proposed_sums->poses, a.result.grid_size);
  ASSERT_EQ(b.proposals.size(), a.proposals.size());
  for (std::size_t k = 0; k < a.proposals.size(); ++k) {
    EXPECT_EQ(b.proposals[k].x_px, a.proposals[k].x_px) << k;
    EXPECT_EQ(b.proposals[k].y_px, a.proposals[k].y_px) << k;
    EXPECT_EQ(b.proposals[k].heading_index, a.proposals[k].heading_index) << k;
  }
  EXPECT_EQ(b.result.best.x_px, a.result.best.x_px);
  EXPECT_EQ(b.result.best.y_px, a.result.best.y_px);
  EXPECT_DOUBLE_EQ(b.result.best.heading_rad, a.result.best.heading_rad);
  EXPECT_EQ(b.result.pairs_scored, a.result.pairs_scored);
  SearchResult kept_view;
  kept_view.scored = b.proposed;
  kept_view.sums = b.proposed_sums;
  const double kept_mass = ComputePosterior(kept_view, kMpp, 0.05).kept_mass;
  EXPECT_LT(kept_mass, 1.0);
  EXPECT_LE(b.coverage, a.coverage + 1e-6);
  EXPECT_GE(b.coverage, a.coverage - (1.0 - kept_mass) - 1e-6);
  const double conf_a = CascadeConfidence(a, kMpp, 0.05), conf_b = CascadeConfidence(b, kMpp, 0.05);
  EXPECT_LE(conf_b, conf_a + 1e-6);
  EXPECT_GE(conf_b, conf_a - (1.0 - kept_mass) - 1e-6);
  EXPECT_GT(conf_a, 0.0);
}

TEST(Ensemble, ViewsScoredSideBySideGiveTheEnergiesOfOneThread) {
  // Two dense siamese nets (untrained, a tile BEV and one with context) and the template model,
  // each at two views: scored on two threads (the views side by side), every energy equals the
  // one-thread pass, and the pooled sum keeps the views' order.
  auto tile_net = UntrainedSiamese(5), context_net = UntrainedSiamese(6, kTile + 8);
  Ensemble ensemble;
  ensemble.Add(*tile_net, "tile.ecml");
  ensemble.Add(*context_net, "context.ecml");
  TemplateModel match;
  const auto renderer = Renderer();
  std::vector<EnsembleMember> members = ensemble.Views(2, false);
  for (const EnsembleMember& m : WithQuarterTurns({{&match, &renderer, 0.5, "match"}}, 2)) members.push_back(m);
  ASSERT_EQ(members.size(), 6u);
  const Scene scene = MakeScene(13);
  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, HeadingRange{scene.heading_deg, 3.0});
  const std::vector<GridPose> poses = EveryNthPose(grid, 2, 3);
  const auto energies = [&](int threads) {
    torch::set_num_threads(threads);
    EnsemblePoseEnergy energy(members, scene.scan, scene.map, 64);
    std::vector<float> e = energy(poses);
    const std::vector<float> again = energy(poses);  // headings seen: looked up on this thread
    EXPECT_EQ(e, again) << threads << " threads";
    return e;
  };
  const std::vector<float> one = energies(1), two = energies(2);
  EXPECT_EQ(torch::get_num_threads(), 2);  // the caller's thread count is restored
  ASSERT_EQ(one.size(), poses.size());
  ASSERT_EQ(two.size(), poses.size());
  float spread = 0.0f;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_NEAR(two[i], one[i], 1e-5f * (1.0f + std::abs(one[i]))) << "pose " << i;
    spread = std::max(spread, std::abs(one[i] - one[0]));
  }
  EXPECT_GT(spread, 1e-3f);  // the energies are not constant
  // A worker's failure reaches the caller with its message.
  BrokenModel broken;
  torch::set_num_threads(2);
  EnsemblePoseEnergy failing({{&match, &renderer, 1.0, "match"}, {&broken, &renderer, 1.0, "broken"}}, scene.scan,
                             scene.map, 64);
  try {
    failing(poses);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "broken.ecml: scoring failed");
  }
  EXPECT_EQ(torch::get_num_threads(), 2);
  torch::set_num_threads(1);
}

TEST(Ensemble, TurnsAndMirrorsMapPosesExactlyAndExpandMembers) {
  const GridPose p{5, 9, 2, 30.0};
  const GridPose one = TurnPose(p, 40, 30, 1);
  EXPECT_EQ(one.x_px, 9);
  EXPECT_EQ(one.y_px, 35);  // 40 - 5: the map's east edge becomes its top
  EXPECT_DOUBLE_EQ(one.heading_deg, 120.0);
  EXPECT_EQ(one.heading_index, 2);
  const GridPose two = TurnPose(p, 40, 30, 2);
  EXPECT_EQ(two.x_px, 35);
  EXPECT_EQ(two.y_px, 21);
  const GridPose four = TurnPose(p, 40, 30, 4);
  EXPECT_EQ(four.x_px, p.x_px);
  EXPECT_EQ(four.y_px, p.y_px);
  EXPECT_DOUBLE_EQ(four.heading_deg, 390.0);
  TemplateModel match;
  const auto renderer = Renderer();
  const std::vector<EnsembleMember> base{{&match, &renderer, 1.0, "a"}, {&match, &renderer, 2.0, "b"}};
  const auto views = WithQuarterTurns(base, 2);
  ASSERT_EQ(views.size(), 4u);
  EXPECT_EQ(views[0].quarter_turns, 0);
  EXPECT_EQ(views[1].quarter_turns, 2);
  EXPECT_EQ(views[3].name, "b");
  EXPECT_EQ(WithQuarterTurns(base, 4).size(), 8u);
  EXPECT_THROW(WithQuarterTurns(base, 3), Error);
  const GridPose m = MirrorPose(p, 40);
  EXPECT_EQ(m.x_px, 35);
  EXPECT_EQ(m.y_px, 9);
  EXPECT_DOUBLE_EQ(m.heading_deg, 150.0);
  const auto mirrored = WithMirror(base);
  ASSERT_EQ(mirrored.size(), 4u);
  EXPECT_FALSE(mirrored[0].mirrored);
  EXPECT_TRUE(mirrored[1].mirrored);
  EXPECT_EQ(mirrored[1].name, "a");
  EXPECT_EQ(WithQuarterTurns(WithMirror(base), 4).size(), 16u);
}

// The cascade's proposals pooled from several dense views (the shipped pair at two views each,
// as the dense search alone pools them): the proposals are the distinct minima of the pooled
// energy of every pose, which differs from the first model's own, and the coverage is the pooled
// posterior's mass (at temperature 1) on the refined poses. A view that is not dense is refused.
TEST(Cascade, PooledViewsPropose) {
  const TwoNetViews nets(31, false);
  const std::vector<EnsembleMember> views = nets.ensemble.Views(2, false);
  ASSERT_EQ(views.size(), 4u);
  TemplateModel scorer;
  const auto scorer_renderer = Renderer();
  const Scene scene = MakeScene(17);
  SearchOptions options;
  options.headings = HeadingRange{scene.heading_deg, 2.0};
  CascadeOptions c;
  c.proposals = 3;
  c.proposal_temperature = 1.0;
  const CascadeResult r = LocalizeCascade(views, scorer, scorer_renderer, scene.scan, scene.map, options, c);

  const PoseGrid grid(scene.map.width(), scene.map.height(), kTile, options.headings);
  EnsemblePoseEnergy pooled(views, scene.scan, scene.map);
  const std::vector<float> energies = pooled.ScoreGrid(grid);
  std::vector<GridPose> poses;
  for (std::size_t k = 0; k < grid.size(); ++k) poses.push_back(grid.PoseAt(k));
  const std::vector<std::size_t> minima = DistinctMinima(poses, energies, c.proposals, c.nms_px);
  ASSERT_EQ(r.proposals.size(), minima.size());
  for (std::size_t k = 0; k < minima.size(); ++k) {
    EXPECT_EQ(r.proposals[k].x_px, poses[minima[k]].x_px) << k;
    EXPECT_EQ(r.proposals[k].y_px, poses[minima[k]].y_px) << k;
    EXPECT_EQ(r.proposals[k].heading_index, poses[minima[k]].heading_index) << k;
  }
  // The first model alone scores otherwise: the pooling is not a no-op.
  EnsemblePoseEnergy first({views.front()}, scene.scan, scene.map);
  const std::vector<float> alone = first.ScoreGrid(grid);
  double differ = 0;
  for (std::size_t k = 0; k < alone.size(); ++k) differ = std::max(differ, std::abs(double(alone[k]) - energies[k]));
  EXPECT_GT(differ, 1e-3);
  // The coverage: the pooled posterior at temperature 1 on the refined poses.
  const double e0 = *std::min_element(energies.begin(), energies.end());
  double total = 0, refined = 0;
  const auto key = [](int x, int y, double deg) { return std::make_tuple(x, y, std::llround(deg * 1000)); };
  std::set<std::tuple<int, int, long long>> refined_poses;
  for (const ScoredPose& s : r.result.scored) refined_poses.insert(key(s.x_px, s.y_px, s.heading_deg));
  ASSERT_FALSE(refined_poses.empty());
  for (std::size_t k = 0; k < energies.size(); ++k) {
    const double w = std::exp(-(double(energies[k]) - e0));
    total += w;
    if (refined_poses.count(key(poses[k].x_px, poses[k].y_px, poses[k].heading_deg))) refined += w;
  }
  EXPECT_NEAR(r.coverage, refined / total, 1e-4);

  std::vector<EnsembleMember> with_cct = views;
  const auto renderer = Renderer();
  with_cct.push_back({&scorer, &renderer, 1.0, "cct.ecml"});
  try {
    LocalizeCascade(with_cct, scorer, scorer_renderer, scene.scan, scene.map, options, c);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dense"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::localize
