/// The dense two-tower energy: the FFT correlation against a direct conv2d, dense scores
/// against pair scores, window scores against the dense volume, gradients, and the model file.
#include "ecml/model/siamese.h"

#include <random>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/model/energy_net.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_file.h"
#include "ecml/model/window_tiles.h"
#include "testing.h"

namespace ecml::model {
namespace {

ModelSpec SiameseSpec(int tile_px = 16) {
  ModelSpec spec;
  spec.arch = "siamese";
  spec.tile_px = tile_px;
  spec.arch_options = {{"hidden", 8}, {"embed", 4}, {"layers", 2}};
  spec.mean = {0.2f, 0.4f, 0.45f, 0.5f};
  spec.stdev = {0.3f, 0.25f, 0.2f, 0.22f};
  return spec;
}

TEST(FastFftSize, IsTheNextProductOfTwoThreeAndFive) {
  EXPECT_EQ(FastFftSize(1), 1);
  EXPECT_EQ(FastFftSize(7), 8);
  EXPECT_EQ(FastFftSize(192), 192);
  EXPECT_EQ(FastFftSize(193), 200);
  EXPECT_EQ(FastFftSize(1021), 1024);
}

TEST(CorrelateValid, EqualsADirectConvolution) {
  torch::manual_seed(3);
  // Odd, prime-ish sizes: the FFT grid is padded past the map, and must not wrap.
  auto features = torch::randn({5, 37, 29});
  auto templates = torch::randn({3, 5, 11, 7});
  auto fft = CorrelateValid(features, templates);
  auto direct = torch::conv2d(features.unsqueeze(0), templates)[0];  // conv2d is a correlation
  ASSERT_EQ(fft.sizes(), direct.sizes());
  EXPECT_LT((fft - direct).abs().max().item<double>(), 1e-3 * direct.abs().max().item<double>());
}

TEST(Siamese, DenseScoresOfATileSizedMapAreThePairScore) {
  torch::manual_seed(4);
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(net->dense());
  auto lidar = torch::rand({1, 16, 16}), tile = torch::rand({3, 16, 16});
  const double pair = net->Score(lidar.unsqueeze(0), tile.unsqueeze(0)).item<double>();
  auto dense = net->ScoreAllPositions(lidar.unsqueeze(0), net->MapFeatures(tile));
  ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{1, 1, 1}));
  EXPECT_NEAR(dense.item<double>(), pair, 1e-4 * (1 + std::abs(pair)));
  EXPECT_NEAR(net->ScoreTiles(lidar, tile.unsqueeze(0)).item<double>(), pair, 1e-4 * (1 + std::abs(pair)));
}

TEST(Siamese, AStandardizedMapIsBlindToEachChannelsGainAndOffsetAndToItsNoDataPixels) {
  torch::manual_seed(3);
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  auto map = torch::rand({3, 40, 48}) * 0.5 + 0.1;
  // Another camera's colours: a gain and an offset per channel, and a no-data (black) border.
  auto gain = torch::tensor({1.6f, 0.7f, 1.2f}).view({3, 1, 1}), offset = torch::tensor({-0.05f, 0.2f, 0.1f}).view({3, 1, 1});
  auto other = map * gain + offset;
  auto with_border = torch::zeros({3, 40, 56});
  with_border.narrow(2, 0, 48).copy_(other);
  EXPECT_FALSE(net->map_standardize());
  const auto plain = net->MapFeatures(map), plain_other = net->MapFeatures(other);
  EXPECT_GT((plain - plain_other).abs().max().item<double>(), 1e-2);  // the training statistics see the shift
  net->set_map_standardize(true);
  const auto a = net->MapFeatures(map), b = net->MapFeatures(other);
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-4);
  // The black border takes no part in the statistics: away from it (the tower's reach) the
  // features are the same.
  const int64_t reach = net->map_feature_radius();
  const auto c = net->MapFeatures(with_border).narrow(2, 0, 48 - reach);
  EXPECT_LT((a.narrow(2, 0, 48 - reach) - c).abs().max().item<double>(), 1e-4);
}

TEST(Siamese, TheKeptMapSpectrumGivesFreshScoresAndFollowsItsFeatures) {
  torch::manual_seed(6);
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  auto lidar = torch::rand({2, 1, 16, 16});
  auto features = net->MapFeatures(torch::rand({3, 41, 37}));
  auto templates = net->siamese()->LidarTemplates(net->NormalizeLidar(lidar));
  const auto fresh = [&](const torch::Tensor& f, int t) { return CorrelateValid(f, templates.narrow(0, t, 1))[0]; };
  // Two headings (calls) on one map: the second reuses the first's spectrum.
  for (int t = 0; t < 2; ++t)
    EXPECT_TRUE(torch::allclose(net->ScoreAllPositions(lidar.narrow(0, t, 1), features)[0], fresh(features, t), 1e-5, 1e-6));
  // Features changed in place (a new version) and another map's features are transformed anew.
  features.mul_(-2.0);
  EXPECT_TRUE(torch::allclose(net->ScoreAllPositions(lidar.narrow(0, 0, 1), features)[0], fresh(features, 0), 1e-5, 1e-6));
  auto other = net->MapFeatures(torch::rand({3, 41, 37}));
  EXPECT_TRUE(torch::allclose(net->ScoreAllPositions(lidar.narrow(0, 1, 1), other)[0], fresh(other, 1), 1e-5, 1e-6));
  EXPECT_FALSE(torch::allclose(fresh(other, 1), fresh(features, 1), 1e-3, 1e-3));
  // More maps than are kept, interleaved heading by heading as an ensemble of views asks.
  std::vector<torch::Tensor> views;
  for (std::size_t v = 0; v < EnergyNet::kSpectraKept + 2; ++v) views.push_back(net->MapFeatures(torch::rand({3, 30, 33})));
  for (int t = 0; t < 2; ++t)
    for (const torch::Tensor& v : views)
      EXPECT_TRUE(torch::allclose(net->ScoreAllPositions(lidar.narrow(0, t, 1), v)[0], fresh(v, t), 1e-5, 1e-6));
  EXPECT_EQ(net->kept_spectra(), EnergyNet::kSpectraKept);
  // Features that only the net still holds are let go at the next call (their query is over).
  views.clear();
  features = torch::Tensor();
  other = torch::Tensor();
  auto next = net->MapFeatures(torch::rand({3, 30, 33}));
  net->ScoreAllPositions(lidar.narrow(0, 0, 1), next);
  EXPECT_EQ(net->kept_spectra(), 1u);
}

TEST(Siamese, WindowScoresAreTheDenseVolumeAtEachTile) {
  torch::manual_seed(5);
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  auto lidar = torch::rand({1, 16, 16}), window = torch::rand({3, 40, 52});
  auto volume = net->ScoreAllPositions(lidar.unsqueeze(0), net->MapFeatures(window))[0];
  ASSERT_EQ(volume.sizes(), (std::vector<int64_t>{25, 37}));
  auto top_left = torch::tensor({0, 0, 36, 24, 7, 3, 36, 0, 0, 24}, torch::kLong).view({5, 2});
  auto scores = net->ScoreWindow(lidar, window, top_left);
  for (int i = 0; i < 5; ++i) {
    const auto x = top_left[i][0].item<int64_t>(), y = top_left[i][1].item<int64_t>();
    EXPECT_FLOAT_EQ(scores[i].item<float>(), volume[y][x].item<float>()) << "tile " << i;
  }
  // A tile outside the window is refused, not read out of bounds.
  EXPECT_THROW(net->ScoreWindow(lidar, window, torch::tensor({37, 0}, torch::kLong).view({1, 2})), c10::Error);
}

TEST(Siamese, TheWindowLossBackPropagatesIntoBothTowers) {
  torch::manual_seed(6);
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  auto lidar = torch::rand({1, 16, 16}), window = torch::rand({3, 32, 32});
  auto top_left = torch::stack({torch::arange(17).repeat(17), torch::arange(17).repeat_interleave(17)}, 1);
  auto scores = net->ScoreWindow(lidar, window, top_left);
  (-torch::log_softmax(scores, 0)[8 * 17 + 8]).backward();
  auto s = net->siamese();
  for (auto* tower : {&s->lidar_tower, &s->sat_tower})
    for (const auto& p : (*tower)->parameters()) {
      ASSERT_TRUE(p.grad().defined());
      EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0);
    }
  EXPECT_GT(s->log_scale.grad().abs().item<double>(), 0.0);
}

TEST(Siamese, ModelFileRoundTripsAndUnknownOptionsAreRefused) {
  torch::manual_seed(7);
  testing::TempDir dir;
  auto net = CreateEnergyNet(SiameseSpec(), torch::kCPU);
  net->train(false);
  SaveModelFile(dir.file("s.ecml"), *net);
  auto back = LoadModelFile(dir.file("s.ecml"), torch::kCPU);
  EXPECT_EQ(back->spec().arch, "siamese");
  EXPECT_TRUE(back->dense());
  torch::NoGradGuard no_grad;
  auto lidar = torch::rand({2, 1, 16, 16}), tile = torch::rand({2, 3, 16, 16});
  EXPECT_TRUE(torch::equal(net->Score(lidar, tile), back->Score(lidar, tile)));
  ModelSpec bad = SiameseSpec();
  bad.arch_options = {{"embed_dim", 8}};
  try {
    CreateEnergyNet(bad, torch::kCPU);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown option 'embed_dim'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::model

namespace ecml::model {
namespace {

TEST(Siamese, TiledMapFeaturesEqualTheWholeMapPass) {
  torch::manual_seed(5);
  Siamese net(SiameseOptions().hidden(8).embed(4).layers(4));
  net->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor map = torch::randn({1, 3, 150, 133});
  const torch::Tensor whole = net->SatFeatures(map);
  for (int64_t tile : {32, 64, 100}) {
    const torch::Tensor tiled = net->SatFeatures(map, tile);
    ASSERT_EQ(tiled.sizes(), whole.sizes());
    EXPECT_LT((tiled - whole).abs().max().item<float>(), 1e-4f) << "tile " << tile;
  }
  // A margin one pixel short of the receptive radius would not be exact: the radius is the sum
  // of the dilations 1 + 2 + 4 + 8.
  EXPECT_EQ(net->ReceptiveRadius(), 15);
}

}  // namespace
}  // namespace ecml::model

namespace ecml::model {
namespace {

/// A siamese whose 24-px BEV sees 4 px of context around its 16-px tiles.
ModelSpec ContextSpec() {
  ModelSpec spec = SiameseSpec(16);
  spec.bev_px = 24;
  return spec;
}

TEST(SiameseContext, EachPositionScoresTheWholeTemplateAsTheMeanOverTheMapPixelsItCovers) {
  torch::manual_seed(8);
  auto net = CreateEnergyNet(ContextSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  EXPECT_EQ(net->lidar_px(), 24);
  EXPECT_EQ(net->tile_px(), 16);
  const int64_t h = 31, w = 27, p = 4, big = 24;
  auto lidar = torch::rand({1, 1, big, big});
  auto features = net->MapFeatures(torch::rand({3, h, w}));
  auto dense = net->ScoreAllPositions(lidar, features);
  ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{1, h - 16 + 1, w - 16 + 1}));  // the tiles' positions
  auto templates = net->siamese()->LidarTemplates(net->NormalizeLidar(lidar))[0];  // [C, 24, 24]
  namespace F = torch::nn::functional;
  auto padded = F::pad(features.unsqueeze(0), F::PadFuncOptions({p, p, p, p}))[0];
  auto on_map = F::pad(torch::ones({1, 1, h, w}), F::PadFuncOptions({p, p, p, p}))[0][0];
  // Corners (a quarter of the template off the map), edges and the middle.
  for (int64_t y : {int64_t{0}, int64_t{7}, h - 16})
    for (int64_t x : {int64_t{0}, int64_t{5}, w - 16}) {
      auto crop = padded.narrow(1, y, big).narrow(2, x, big);
      const double pixels = on_map.narrow(0, y, big).narrow(1, x, big).sum().item<double>();
      const double expected = (templates * crop).sum().item<double>() * big * big / pixels;
      EXPECT_NEAR(dense[0][y][x].item<double>(), expected, 1e-4 * (1 + std::abs(expected))) << x << ", " << y;
      if (x == 5 && y == 7) {
        EXPECT_EQ(pixels, big * big);  // wholly on the map: the plain correlation
      }
    }
  // Training takes the differentiable path: the same scores.
  torch::GradMode::set_enabled(true);
  auto with_grad = net->ScoreAllPositions(lidar, features.clone().requires_grad_(true));
  torch::GradMode::set_enabled(false);
  EXPECT_TRUE(torch::allclose(with_grad, dense, 1e-5, 1e-6));
}

TEST(SiameseContext, ATileWithItsContextScoresAsItsPositionAndATileAloneAsTheTemplatesCentre) {
  torch::manual_seed(9);
  auto net = CreateEnergyNet(ContextSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  auto lidar = torch::rand({1, 24, 24});
  // A map the BEV's size has the tile at its centre wholly covered: ScoreTiles of the 24-px tile
  // (what training scores its random distant tiles with) is that dense position.
  auto map = torch::rand({3, 24, 24});
  auto dense = net->ScoreAllPositions(lidar.unsqueeze(0), net->MapFeatures(map))[0];
  ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{9, 9}));
  const double with_context = net->ScoreTiles(lidar, map.unsqueeze(0)).item<double>();
  EXPECT_NEAR(dense[4][4].item<double>(), with_context, 1e-4 * (1 + std::abs(with_context)));
  // A tile without context meets the template's centre: Score and ScoreTiles agree.
  auto tile = map.narrow(1, 4, 16).narrow(2, 4, 16).unsqueeze(0);
  const double pair = net->Score(lidar.unsqueeze(0), tile).item<double>();
  EXPECT_NEAR(net->ScoreTiles(lidar, tile).item<double>(), pair, 1e-4 * (1 + std::abs(pair)));
  auto templates = net->siamese()->LidarTemplates(net->NormalizeLidar(lidar.unsqueeze(0)));
  const double centre = (templates[0].narrow(1, 4, 16).narrow(2, 4, 16) *
                         net->siamese()->SatFeatures(net->NormalizeSat(tile))[0]).sum().item<double>() * 24 * 24 / (16 * 16);
  EXPECT_NEAR(pair, centre, 1e-4 * (1 + std::abs(centre)));
  // A BEV of the tile's size is refused, naming both shapes.
  try {
    net->Score(torch::rand({1, 1, 16, 16}), tile);
    FAIL() << "no error";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("lidar [B, 1, 24, 24]"), std::string::npos) << e.what();
  }
}

TEST(SiameseContext, TheBevSideRoundTripsAndIsRefusedWhereItCannotWork) {
  torch::manual_seed(10);
  testing::TempDir dir;
  auto net = CreateEnergyNet(ContextSpec(), torch::kCPU);
  SaveModelFile(dir.file("c.ecml"), *net);
  auto back = LoadModelFile(dir.file("c.ecml"), torch::kCPU);
  EXPECT_EQ(back->spec().bev_px, 24);
  EXPECT_EQ(BevOptionsFor(back->spec()).size_px, 24);
  EXPECT_FALSE(ToJson(SiameseSpec()).contains("bev_px"));  // tile-sized BEVs: files as before
  EXPECT_EQ(NetworkDifference(SiameseSpec(16), ContextSpec()), "bev_px: 16 vs 24");
  const auto refused = [](ModelSpec spec, const std::string& what) {
    try {
      ValidateModelSpec(spec, "spec.json");
      ADD_FAILURE() << "no error for " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  ModelSpec odd = ContextSpec();
  odd.bev_px = 23;
  refused(odd, "spec.json: bev_px 23 must be 0 or at least tile_px (16), by an even number of pixels");
  ModelSpec smaller = ContextSpec();
  smaller.bev_px = 8;
  refused(smaller, "bev_px 8 must be 0 or at least tile_px");
  ModelSpec cct = ContextSpec();
  cct.arch = "ecml-ct";
  refused(cct, "only the siamese takes");
}

/// A scan of walls and poles around the sensor, all above it: every point is drawn.
PointCloud StructuredScan(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud cloud;
  for (int wall = 0; wall < 12; ++wall) {  // segments at random places and angles
    const float cx = 40 * u(rng), cy = 40 * u(rng), a = 3.2f * u(rng), len = 8 + 6 * u(rng);
    for (int i = 0; i < 200; ++i) {
      const float t = len * u(rng);
      cloud.points.push_back({cx + t * std::cos(a), cy + t * std::sin(a), 0.5f + 0.5f * (u(rng) + 1), 0.5f});
    }
  }
  for (int pole = 0; pole < 30; ++pole) {
    const float x = 45 * u(rng), y = 45 * u(rng);
    for (int i = 0; i < 20; ++i) cloud.points.push_back({x + 0.2f * u(rng), y + 0.2f * u(rng), 1.0f + u(rng) * 0.5f, 0.5f});
  }
  return cloud;
}

double Correlation(const torch::Tensor& a, const torch::Tensor& b) {
  auto x = a.flatten() - a.mean(), y = b.flatten() - b.mean();
  return ((x * y).sum() / (x.norm() * y.norm())).item<double>();
}

// The drawing at heading h + a is the drawing at h turned by a: TurnImages turns the way the
// renderer does (a wrong sign or centre would match the drawing at h - a instead).
TEST(TurnImages, TurnsLikeTheRendererDrawsTheNextHeading) {
  bev::BevOptions o;
  o.size_px = 64;
  const bev::BevRenderer renderer(o);
  const PointCloud cloud = StructuredScan(5);
  const double h = 30.0;
  const auto at = [&](double deg) { return ImageToTensor(renderer.Render(cloud, DegToRad(deg))).unsqueeze(0); };
  const torch::Tensor base = at(h);
  for (double a : {8.0, -8.0, 20.0}) {
    const torch::Tensor turned = TurnImages(base, {a, -a});
    ASSERT_EQ(turned.sizes(), (std::vector<int64_t>{2, base.size(1), 64, 64}));
    const double right = Correlation(turned[0], at(h + a)), wrong = Correlation(turned[1], at(h + a));
    EXPECT_GT(right, 0.6) << a;
    EXPECT_GT(right, Correlation(base, at(h + a)) + 0.3) << a;  // better than not turning
    EXPECT_GT(right, wrong + 0.3) << a;
  }
  // A quarter turn on a pixel grid is exact (up to interpolation at the 1e-5 level): rot90.
  const torch::Tensor quarter = TurnImages(base, {90.0})[0];
  EXPECT_LT((quarter - torch::rot90(base[0], 1, {1, 2})).abs().max().item<double>(), 1e-3);
  EXPECT_LT((TurnImages(base, {0.0})[0] - base[0]).abs().max().item<double>(), 1e-5);
}

// A turned template is close to the template of the BEV drawn at the turned heading, and the
// dense scores made from it are close to that heading's exact scores: closer than the scores of
// the untouched template (so the turn carries the heading's information). A turn of 0 is exact.
TEST(TemplateTurn, TurnedScoresFollowTheHeadingAndATurnOfZeroIsExact) {
  torch::manual_seed(12);
  ModelSpec spec = SiameseSpec(32);
  spec.arch_options = {{"hidden", 8}, {"embed", 4}, {"layers", 3}};
  auto net = CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  bev::BevOptions o;
  o.size_px = 32;
  o.mpp = 1.83;
  const bev::BevRenderer renderer(o);
  const PointCloud cloud = StructuredScan(7);
  const auto at = [&](double deg) {
    return ImageToTensor(renderer.Render(cloud, DegToRad(deg))).narrow(0, 0, spec.lidar_channels()).unsqueeze(0);
  };
  auto features = net->MapFeatures(torch::rand({3, 80, 80}));
  EXPECT_EQ(net->template_turn_deg(), 0.0);
  EXPECT_THROW(net->TurnableTemplate(at(10)), Error);  // not switched on
  EXPECT_THROW(net->set_template_turn_deg(-1.0), Error);
  EXPECT_THROW(net->set_template_turn_deg(kMaxTemplateTurnDeg + 1), Error);
  net->set_template_turn_deg(4.0);
  EXPECT_EQ(net->template_turn_deg(), 4.0);
  const torch::Tensor lidar_template = net->TurnableTemplate(at(10));
  EXPECT_THROW(net->ScoreTurnedTemplate(lidar_template, {4.5}, features), std::logic_error);  // beyond the set turn: a bug
  const torch::Tensor turned = net->ScoreTurnedTemplate(lidar_template, {0.0, 4.0, -4.0}, features);
  ASSERT_EQ(turned.sizes(), (std::vector<int64_t>{3, 49, 49}));
  const torch::Tensor exact0 = net->ScoreAllPositions(at(10), features)[0];
  EXPECT_LT((turned[0] - exact0).abs().max().item<double>(), 1e-5 * (1 + exact0.abs().max().item<double>()));
  for (int t : {1, 2}) {
    const double a = t == 1 ? 4.0 : -4.0;
    const torch::Tensor exact = net->ScoreAllPositions(at(10 + a), features)[0];
    EXPECT_GT(Correlation(turned[t], exact), Correlation(exact0, exact)) << a;
    EXPECT_GT(Correlation(turned[t], exact), 0.9) << a;
  }
  // Templates keep their length: unit vectors times the scale over the area.
  auto templates = net->siamese()->LidarTemplates(net->NormalizeLidar(at(10)));
  auto t2 = net->siamese()->TurnTemplates(templates, {3.0});
  EXPECT_NEAR(t2.norm(2, 1).mean().item<double>(), templates.norm(2, 1).mean().item<double>(), 1e-5);
  // Nets that do not turn templates report 0 whatever they are told.
  auto cct = CreateEnergyNet(ModelSpec{}, torch::kCPU);
  cct->set_template_turn_deg(2.0);
  EXPECT_EQ(cct->template_turn_deg(), 0.0);
}

}  // namespace
}  // namespace ecml::model
