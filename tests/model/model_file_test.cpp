#include "ecml/model/model_file.h"

#include <cstring>
#include <fstream>
#include <functional>

#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "testing.h"

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "\"" << (text) << "\" lacks \"" << (part) << "\""

namespace ecml::model {
namespace {

ModelSpec TestSpec(const std::string& arch) {
  ModelSpec spec;
  spec.arch = arch;
  spec.bev_channels = {"occupancy", "max_height"};
  spec.height_reference = "ground";
  spec.min_height_m = 0.3;
  spec.mean = {0.1f, 0.2f, 0.4f, 0.5f, 0.45f};
  spec.stdev = {0.3f, 0.25f, 0.2f, 0.21f, 0.22f};
  spec.temperature = 0.37;
  spec.info = {{"data", "unit test"}, {"steps", 3}};
  return spec;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no ecml::Error)";
}

TEST(ModelSpec, JsonRoundTripAndValidation) {
  const ModelSpec spec = TestSpec("cct-4");
  const ModelSpec back = ModelSpecFromJson(nlohmann::json::parse(ToJson(spec).dump()));
  EXPECT_EQ(ToJson(back), ToJson(spec));
  auto j = ToJson(spec);
  j["bev_channels"] = {"occupancy", "colour"};
  EXPECT_CONTAINS(ErrorOf([&] { ModelSpecFromJson(j, "x.json"); }), "colour");
  j = ToJson(spec);
  j["mean"] = {0.1, 0.2};
  EXPECT_CONTAINS(ErrorOf([&] { ModelSpecFromJson(j, "x.json"); }), "x.json: mean/stdev");
  j = ToJson(spec);
  j["tile_px"] = "big";
  EXPECT_CONTAINS(ErrorOf([&] { ModelSpecFromJson(j, "x.json"); }), "tile_px");
}

TEST(ModelSpec, EveryArchNameHasOneKind) {
  EXPECT_EQ(KindOfArch("ecml-ct"), ModelKind::kCct);
  EXPECT_EQ(KindOfArch("cct-7/3x1"), ModelKind::kCct);
  EXPECT_EQ(KindOfArch("ecml-cnn"), ModelKind::kCnn);
  EXPECT_EQ(KindOfArch("classifier"), ModelKind::kClassifier);
  EXPECT_EQ(KindOfArch("siamese"), ModelKind::kSiamese);
  EXPECT_EQ(KindOfArch("rsl"), ModelKind::kRsl);
  EXPECT_TRUE(IsDense(ModelKind::kSiamese) && IsDense(ModelKind::kRsl));
  EXPECT_FALSE(IsDense(ModelKind::kCct) || IsDense(ModelKind::kCnn) || IsDense(ModelKind::kClassifier));
  EXPECT_CONTAINS(ErrorOf([] { KindOfArch("ecml-tc", "m.ecml"); }), "m.ecml: unknown model architecture 'ecml-tc'");
  // A model file of no known kind is refused when its spec is read, naming the file.
  auto j = ToJson(TestSpec("ecml-ct"));
  j["arch"] = "transformer";
  EXPECT_CONTAINS(ErrorOf([&] { ModelSpecFromJson(j, "x.json"); }), "x.json: unknown model architecture 'transformer'");
  // The kind decides which networks take a BEV larger than the tile.
  ModelSpec wide = TestSpec("siamese");
  wide.bev_px = 96;
  EXPECT_NO_THROW(ValidateModelSpec(wide));
  wide.arch = "ecml-cnn";
  EXPECT_CONTAINS(ErrorOf([&] { ValidateModelSpec(wide, "w"); }), "only the siamese takes");
}

TEST(ModelSpec, NetworkDifferenceIgnoresWhatTrainingFits) {
  ModelSpec a = TestSpec("ecml-ct"), b = a;
  b.temperature = 3.0;
  b.info = {{"steps", 7}};
  EXPECT_EQ(NetworkDifference(a, b), "");
  b.arch_options = {{"num_layers", 3}};
  EXPECT_EQ(NetworkDifference(a, b), "arch_options: {} vs {\"num_layers\":3}");
}

TEST(ModelSpec, BevOptionsFollowTheSpec) {
  const auto o = BevOptionsFor(TestSpec("ecml-ct"));
  EXPECT_EQ(o.size_px, 64);
  EXPECT_DOUBLE_EQ(o.mpp, 1.83);
  ASSERT_EQ(o.channels.size(), 2u);
  EXPECT_EQ(o.channels[0], bev::BevChannel::kOccupancy);
  EXPECT_EQ(o.channels[1], bev::BevChannel::kMaxHeight);
  EXPECT_EQ(o.height_reference, bev::HeightReference::kGroundPlane);
  EXPECT_DOUBLE_EQ(o.min_height_m, 0.3);
  // A default spec is meant for the KITTI mount: z > 0 for that sensor, from a sensor at any
  // height (above the fitted ground plane); mount 0 is the paper's z > 0 in the sensor frame.
  ModelSpec kitti;
  EXPECT_EQ(BevOptionsFor(kitti).height_reference, bev::HeightReference::kGroundPlane);
  EXPECT_DOUBLE_EQ(BevOptionsFor(kitti).min_height_m, kDefaultMountHeightM);
  ModelSpec paper;
  paper.mount_height_m = 0;
  EXPECT_EQ(BevOptionsFor(paper).height_reference, bev::HeightReference::kSensor);
  EXPECT_DOUBLE_EQ(BevOptionsFor(paper).min_height_m, 0.0);
  for (const auto* name : {"occupancy", "max_height", "intensity", "density"})
    EXPECT_EQ(bev::BevChannelName(bev::ParseBevChannel(name)), name);
}

TEST(ModelFile, RoundTripGivesTheSameScores) {
  testing::TempDir dir;
  for (const std::string arch : {"ecml-ct", "ecml-cnn"}) {
    torch::manual_seed(20);
    auto net = CreateEnergyNet(TestSpec(arch), torch::kCPU);
    const std::string path = dir.file(arch + ".ecmlmodel");
    SaveModelFile(path, *net);
    torch::manual_seed(21);  // a different init, overwritten by the file
    auto loaded = LoadModelFile(path, torch::kCPU);
    EXPECT_FALSE(loaded->is_training());
    EXPECT_EQ(ToJson(loaded->spec()), ToJson(net->spec()));
    EXPECT_EQ(ToJson(ReadModelSpec(path)), ToJson(net->spec()));
    net->train(false);
    torch::NoGradGuard no_grad;
    auto lidar = torch::rand({3, 2, 64, 64}), sat = torch::rand({3, 3, 64, 64});
    EXPECT_TRUE(loaded->Score(lidar, sat).equal(net->Score(lidar, sat))) << arch;
    // And a fresh net with another seed does score differently (the comparison has teeth).
    auto other = CreateEnergyNet(TestSpec(arch), torch::kCPU);
    other->train(false);
    EXPECT_FALSE(other->Score(lidar, sat).equal(net->Score(lidar, sat)));
  }
}

TEST(ModelFile, CorruptTruncatedForeignAndMissingFilesAreErrors) {
  testing::TempDir dir;
  auto net = CreateEnergyNet(TestSpec("ecml-ct"), torch::kCPU);
  const std::string path = dir.file("m.ecmlmodel");
  SaveModelFile(path, *net);
  const std::string bytes = ReadBytes(path);
  ASSERT_GT(bytes.size(), 1000000u);  // 307,714 fp32 weights

  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  WriteBytes(dir.file("flipped"), flipped);
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("flipped"), torch::kCPU); }), dir.file("flipped"));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("flipped"), torch::kCPU); }), "checksum");

  WriteBytes(dir.file("short"), bytes.substr(0, bytes.size() - 100));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("short"), torch::kCPU); }), dir.file("short"));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("short"), torch::kCPU); }), "truncated");

  WriteCheckedFile(dir.file("ckpt"), "ECMLCKPT01", "something else");
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("ckpt"), torch::kCPU); }), dir.file("ckpt"));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("ckpt"), torch::kCPU); }), "magic");

  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("absent"), torch::kCPU); }), dir.file("absent"));

  // A valid container whose weights belong to another architecture.
  auto cnn = CreateEnergyNet(TestSpec("ecml-cnn"), torch::kCPU);
  auto j = ToJson(net->spec()).dump();
  std::string payload(8, '\0');
  const std::uint64_t n = j.size();
  std::memcpy(payload.data(), &n, 8);
  WriteCheckedFile(dir.file("mixed"), kModelFileMagic, payload + j + SerializeModule(cnn->module()));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("mixed"), torch::kCPU); }), dir.file("mixed"));
  EXPECT_CONTAINS(ErrorOf([&] { LoadModelFile(dir.file("mixed"), torch::kCPU); }), "weights");
}

TEST(ModelFile, EveryFlippedByteIsRefusedWithAMessage) {
  // Exhaustive: each byte of a small model file inverted in turn (header, spec, weights, CRC) is
  // refused with an ecml::Error naming the file: never loaded with changed weights, never a crash.
  testing::TempDir dir;
  ModelSpec spec;
  spec.arch = "siamese";
  spec.tile_px = 8;
  spec.arch_options = {{"hidden", 2}, {"embed", 2}, {"layers", 1}};
  auto net = CreateEnergyNet(spec, torch::kCPU);
  const std::string path = dir.file("small.ecml");
  SaveModelFile(path, *net);
  const std::size_t size = ReadBytes(path).size();
  ASSERT_LT(size, 200000u);
  EXPECT_EQ(testing::CountRefusedByteFlips(path, dir.file("flipped.ecml"),
                                           [](const std::string& p) { LoadModelFile(p, torch::kCPU); }),
            size);
  EXPECT_NO_THROW(LoadModelFile(path, torch::kCPU));  // the original still loads
}

TEST(ModelSpec, AbsurdShapesAreRefusedBeforeAnythingIsAllocated) {
  // A model file's spec is checked before the network is built: a tile, width or depth beyond
  // the ceilings (kMaxTilePx, kMaxWidth, kMaxDepth) is an error naming it, not gigabytes.
  ModelSpec huge_tile = TestSpec("ecml-ct");
  huge_tile.tile_px = 100000;
  EXPECT_CONTAINS(ErrorOf([&] { CreateEnergyNet(huge_tile, torch::kCPU); }), "larger than the limit of 1024");
  for (const auto& [arch, key] : std::vector<std::pair<std::string, std::string>>{
           {"ecml-ct", "embed_dim"}, {"ecml-cnn", "base_channels"}, {"siamese", "hidden"}, {"rsl", "base_channels"}}) {
    ModelSpec s = TestSpec(arch);
    s.arch_options = {{key, 1000000000}};
    EXPECT_CONTAINS(ErrorOf([&] { CreateEnergyNet(s, torch::kCPU); }), "'" + key + "' is 1000000000, outside 0..4096");
  }
  ModelSpec deep = TestSpec("siamese");
  deep.arch_options = {{"layers", 100000}};
  EXPECT_CONTAINS(ErrorOf([&] { CreateEnergyNet(deep, torch::kCPU); }), "outside 0..64");
}

TEST(ModelFile, OptimizerStateRoundTrip) {
  torch::manual_seed(22);
  auto net = CreateEnergyNet(TestSpec("ecml-ct"), torch::kCPU);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  net->Score(torch::rand({2, 2, 64, 64}), torch::rand({2, 3, 64, 64})).sum().backward();
  adam.step();
  const std::string bytes = SerializeOptimizer(adam);
  torch::optim::Adam again(net->parameters(), torch::optim::AdamOptions(1e-3));
  DeserializeOptimizer(again, bytes, "test");
  auto& s1 = static_cast<torch::optim::AdamParamState&>(*adam.state().begin()->second);
  auto& s2 = static_cast<torch::optim::AdamParamState&>(*again.state().at(adam.state().begin()->first));
  EXPECT_EQ(s1.step(), s2.step());
  EXPECT_TRUE(s1.exp_avg().equal(s2.exp_avg()));
}

}  // namespace
}  // namespace ecml::model
