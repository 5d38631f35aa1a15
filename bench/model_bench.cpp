// Energy-model throughput in pairs/s: fp32 vs bf16 autocast vs the split first conv, for
// inference (search) and forward+backward (training). One "pair" = one BEV scored against one
// satellite tile. Candidates: a dense ±R px grid of tiles in one window, as training and search use.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "bench_main.h"
#include "ecml/model/energy_net.h"
#include "ecml/model/siamese.h"
#include "ecml/model/compute.h"
#include "ecml/model/fast_softmax.h"
#include "ecml/localize/localize.h"

#include <map>
#include <vector>

namespace {

using ecml::model::EnergyNet;
using ecml::model::Precision;

constexpr int64_t kTile = 64;

struct Scene {
  torch::Tensor lidar, window, top_left;
};

Scene DenseGrid(int64_t radius_px) {
  torch::manual_seed(1);
  Scene s;
  const int64_t side = 2 * radius_px + 1;
  s.lidar = (torch::rand({1, kTile, kTile}) > 0.8).to(torch::kFloat);
  s.window = torch::rand({3, kTile + side - 1, kTile + side - 1});
  auto g = torch::arange(side, torch::kLong);
  auto grid = torch::meshgrid({g, g}, "xy");
  s.top_left = torch::stack({grid[0].flatten(), grid[1].flatten()}, 1);
  return s;
}

std::shared_ptr<EnergyNet> Net(const std::string& arch) {
  ecml::model::ModelSpec spec;
  spec.arch = arch;
  spec.mean = {0.1f, 0.4f, 0.4f, 0.4f};
  spec.stdev = {0.3f, 0.2f, 0.2f, 0.2f};
  return ecml::model::CreateEnergyNet(spec, torch::kCPU);
}

// Args: arch (0 ecml-ct, 1 ecml-cnn), split first conv (0/1), bf16 (0/1), train (0/1).
void BM_ScoreWindow(benchmark::State& state) {
  const std::string arch = state.range(0) == 0 ? "ecml-ct" : "ecml-cnn";
  const bool split = state.range(1) != 0, bf16 = state.range(2) != 0, train = state.range(3) != 0;
  auto net = Net(arch);
  net->set_precision(bf16 ? Precision::kBFloat16 : Precision::kFloat32);
  net->set_first_conv_mode(split ? ecml::model::FirstConvMode::kSplit : ecml::model::FirstConvMode::kJoint);
  net->train(train);
  const Scene scene = DenseGrid(5);  // 11 x 11 = 121 candidates
  const int64_t n = scene.top_left.size(0);
  for (auto _ : state) {
    if (train) {
      auto scores = split ? net->ScoreWindow(scene.lidar, scene.window, scene.top_left, 128)
                          : net->ScoreWindowJoint(scene.lidar, scene.window, scene.top_left, 128);
      // Softmax-weighted loss over the candidates, as the trainer's expected-tile loss.
      auto loss = -scores.log_softmax(0)[n / 2];
      loss.backward();
      benchmark::DoNotOptimize(loss);
    } else {
      torch::NoGradGuard no_grad;
      auto scores = split ? net->ScoreWindow(scene.lidar, scene.window, scene.top_left, 128)
                          : net->ScoreWindowJoint(scene.lidar, scene.window, scene.top_left, 128);
      benchmark::DoNotOptimize(scores);
    }
  }
  state.counters["pairs/s"] = benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate);
  state.SetLabel(arch + (split ? " split" : " joint") + (bf16 ? " bf16" : " fp32") + (train ? " train" : " infer"));
}

BENCHMARK(BM_ScoreWindow)
    ->ArgsProduct({{0, 1}, {0, 1}, {0, 1}, {0, 1}})
    ->ArgNames({"cnn", "split", "bf16", "train"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->UseRealTime();

// bf16 joint scoring by chunk size (pairs per forward) and intra-op threads: the cache-size
// trade-off behind optim.score_chunk and --batch. Args: arch, chunk, train (0/1), threads.
void BM_Chunk(benchmark::State& state) {
  const std::string arch = state.range(0) == 0 ? "ecml-ct" : "ecml-cnn";
  const int chunk = static_cast<int>(state.range(1));
  const bool train = state.range(2) != 0;
  const int threads = static_cast<int>(state.range(3));
  const int before = torch::get_num_threads();
  torch::set_num_threads(threads);
  auto net = Net(arch);
  net->set_precision(Precision::kBFloat16);
  net->set_first_conv_mode(ecml::model::FirstConvMode::kJoint);
  net->set_max_chunk(chunk);
  net->train(train);
  const Scene scene = DenseGrid(5);
  const int64_t n = scene.top_left.size(0);
  {  // warm-up: oneDNN builds its kernels for these shapes on the first call
    torch::NoGradGuard no_grad;
    net->ScoreWindowJoint(scene.lidar, scene.window, scene.top_left, chunk);
  }
  for (auto _ : state) {
    if (train) {
      auto scores = net->ScoreWindowJoint(scene.lidar, scene.window, scene.top_left, chunk);
      auto loss = -scores.log_softmax(0)[n / 2];
      loss.backward();
      benchmark::DoNotOptimize(loss);
    } else {
      torch::NoGradGuard no_grad;
      benchmark::DoNotOptimize(net->ScoreWindowJoint(scene.lidar, scene.window, scene.top_left, chunk));
    }
  }
  torch::set_num_threads(before);
  state.counters["pairs/s"] = benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate);
  state.SetLabel(arch + " bf16 chunk " + std::to_string(chunk) + (train ? " train" : " infer") + " threads " +
                 std::to_string(threads));
}

BENCHMARK(BM_Chunk)
    ->ArgsProduct({{0, 1}, {8, 32, 128}, {0, 1}, {1, 2}})
    ->ArgNames({"cnn", "chunk", "train", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(4)
    ->UseRealTime();

// The dense Siamese's correlation of one map with 21 heading templates (one ±10° query), one
// heading at a time as ModelPoseEnergy asks: the map's spectrum transformed for every heading
// (kept 0) or once per map (kept 1, what EnergyNet::ScoreAllPositions does without gradients).
// Args: map side in px, kept (0/1). Towers excluded: only the FFT correlation differs.
void BM_DenseHeadings(benchmark::State& state) {
  const int64_t side = state.range(0);
  const bool kept = state.range(1) != 0;
  auto net = Net("siamese");
  net->train(false);
  torch::NoGradGuard no_grad;
  torch::manual_seed(2);
  const torch::Tensor features = net->MapFeatures(torch::rand({3, side, side}));
  const torch::Tensor templates =
      net->siamese()->LidarTemplates(net->NormalizeLidar((torch::rand({21, 1, kTile, kTile}) > 0.8).to(torch::kFloat)));
  for (auto _ : state) {
    if (kept) {
      const ecml::model::FeatureSpectrum spectrum = ecml::model::SpectrumOf(features);
      for (int64_t t = 0; t < 21; ++t)
        benchmark::DoNotOptimize(ecml::model::CorrelateValid(spectrum, templates.narrow(0, t, 1)));
    } else {
      for (int64_t t = 0; t < 21; ++t)
        benchmark::DoNotOptimize(ecml::model::CorrelateValid(features, templates.narrow(0, t, 1)));
    }
  }
  state.SetLabel(std::to_string(side) + " px, 21 headings, spectrum " + (kept ? "kept" : "per heading"));
}

BENCHMARK(BM_DenseHeadings)
    ->ArgsProduct({{192, 384, 768}, {0, 1}})
    ->ArgNames({"map", "kept"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

/// An untrained dense siamese (eval mode) with a `bev`-px BEV around its 64-px tile.
std::shared_ptr<ecml::model::EnergyNet> UntrainedSiamese(int64_t bev) {
  ecml::model::ModelSpec spec;
  spec.arch = "siamese";
  spec.bev_px = static_cast<int>(bev);
  spec.mean = {0.1f, 0.4f, 0.4f, 0.4f};
  spec.stdev = {0.3f, 0.2f, 0.2f, 0.2f};
  auto net = ecml::model::CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  return net;
}

// Where one view of a default query goes (ecml localize on a 192-px map, ±10° at 1°: 21
// headings): the satellite tower over the map, the lidar tower over the 21 BEVs, and the FFT
// correlation of the map's features with the 21 templates; one heading per call, as
// ModelPoseEnergy asks, or all 21 in one call. Args: part (0 sat tower, 1 lidar tower,
// 2 correlation), BEV side (64: the shipped siamese, 96: its partner), batched (0/1), threads.
void BM_DenseParts(benchmark::State& state) {
  const int part = static_cast<int>(state.range(0));
  const int64_t bev = state.range(1), side = 192, headings = 21;
  const bool batched = state.range(2) != 0;
  const int threads = static_cast<int>(state.range(3));
  ecml::model::SetComputeThreads(threads);
  auto net = UntrainedSiamese(bev);
  torch::NoGradGuard no_grad;
  torch::manual_seed(3);
  const torch::Tensor map = torch::rand({3, side, side});
  const torch::Tensor bevs = (torch::rand({headings, 1, bev, bev}) > 0.8).to(torch::kFloat);
  const torch::Tensor features = net->MapFeatures(map);
  const torch::Tensor templates = net->siamese()->LidarTemplates(net->NormalizeLidar(bevs));
  const ecml::model::FeatureSpectrum spectrum = ecml::model::SpectrumOf(features, (bev - kTile) / 2);
  const int64_t step = batched ? headings : 1;
  for (auto _ : state) {
    if (part == 0) {
      benchmark::DoNotOptimize(net->MapFeatures(map));
      continue;
    }
    for (int64_t t = 0; t < headings; t += step) {
      if (part == 1)
        benchmark::DoNotOptimize(net->siamese()->LidarTemplates(net->NormalizeLidar(bevs.narrow(0, t, step))));
      else
        benchmark::DoNotOptimize(ecml::model::ScoreWithContext(spectrum, templates.narrow(0, t, step)));
    }
  }
  static const char* parts[] = {"sat tower (map once)", "lidar tower", "correlation"};
  state.SetLabel(std::string(parts[part]) + ", " + std::to_string(bev) + "-px BEV, 192-px map, 21 headings" +
                 (part == 0 ? "" : batched ? ", one call" : ", one per call") + ", threads " + std::to_string(threads));
}

BENCHMARK(BM_DenseParts)
    ->ArgsProduct({{0, 1, 2}, {64, 96}, {0, 1}, {1, 2}})
    ->ArgNames({"part", "bev", "batched", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

/// One dense view of a 192-px map at 21 headings (1 deg apart), every position scored: each
/// heading's BEV through the lidar tower (turn 0), or with templates turned by up to `turn` deg
/// (EnergyNet::set_template_turn_deg): one tower pass per anchor, a multiple of 2 turn.
void BM_TemplateTurn(benchmark::State& state) {
  const int64_t bev = state.range(0), side = 192;
  const double turn = static_cast<double>(state.range(1));
  ecml::model::SetComputeThreads(1);
  auto net = UntrainedSiamese(bev);
  net->set_template_turn_deg(turn);
  torch::NoGradGuard no_grad;
  torch::manual_seed(3);
  const torch::Tensor map = torch::rand({3, side, side});
  const torch::Tensor features = net->MapFeatures(map);
  const torch::Tensor bevs = (torch::rand({21, 1, bev, bev}) > 0.8).to(torch::kFloat);
  const double first = 36.3;  // a compass prior's headings are not multiples of anything
  std::map<double, std::vector<double>> anchors;  // anchor -> turns
  for (int t = 0; t < 21; ++t) {
    const double h = first + t;
    const double a = turn > 0 ? ecml::localize::ModelPoseEnergy::TemplateAnchor(h, turn) : h;
    anchors[a].push_back(h - a);
  }
  for (auto _ : state) {
    int t = 0;
    for (const auto& [anchor, turns] : anchors) {
      const torch::Tensor one = bevs.narrow(0, t++ % 21, 1);
      benchmark::DoNotOptimize(turn > 0 ? net->ScoreTurnedTemplate(net->TurnableTemplate(one), turns, features)
                                        : net->ScoreAllPositions(one, features));
    }
  }
  state.SetLabel(std::to_string(bev) + "-px BEV, 192-px map, 21 headings, " + std::to_string(anchors.size()) +
                 " tower passes, one thread");
}

BENCHMARK(BM_TemplateTurn)
    ->ArgsProduct({{64, 96}, {0, 1, 2, 3, 5}})
    ->ArgNames({"bev", "turn"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// One turned template (SiameseImpl::TurnTemplates, a turn of 1 deg): what each heading between two
// anchors costs besides its correlation. Args: BEV side (64, 96).
void BM_TurnTemplates(benchmark::State& state) {
  const int64_t bev = state.range(0);
  ecml::model::SetComputeThreads(1);
  auto net = UntrainedSiamese(bev);
  net->set_template_turn_deg(2.0);
  torch::NoGradGuard no_grad;
  torch::manual_seed(3);
  const torch::Tensor kept = net->TurnableTemplate((torch::rand({1, 1, bev, bev}) > 0.8).to(torch::kFloat));
  for (auto _ : state) benchmark::DoNotOptimize(net->siamese()->TurnTemplates(kept, {1.0}));
  state.SetLabel(std::to_string(bev) + "-px BEV, " + std::to_string(kept.size(1)) + " channels, one turn, one thread");
}

BENCHMARK(BM_TurnTemplates)->Arg(64)->Arg(96)->ArgName("bev")->Unit(benchmark::kMillisecond)->UseRealTime();

// The CCT attention's softmax, LibTorch's against ecml's (model/fast_softmax.h), on the scores of
// 32 pairs (2 heads x 256 x 256 each), one thread. Args: ecml's (0/1), bf16 (0/1).
void BM_Softmax(benchmark::State& state) {
  const bool ours = state.range(0) != 0, bf16 = state.range(1) != 0;
  ecml::model::SetComputeThreads(1);
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  const torch::Tensor scores = (torch::randn({32, 2, 256, 256}) * 4).to(bf16 ? torch::kBFloat16 : torch::kFloat);
  for (auto _ : state)
    benchmark::DoNotOptimize(ours ? ecml::model::SoftmaxLastDim(scores) : scores.softmax(-1));
  state.counters["pairs/s"] = benchmark::Counter(32.0 * static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate);
  state.SetLabel(std::string(ours ? "ecml" : "LibTorch") + (bf16 ? " bf16" : " fp32") + ", 32 pairs, one thread");
}

BENCHMARK(BM_Softmax)->ArgsProduct({{0, 1}, {0, 1}})->ArgNames({"ecml", "bf16"})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  torch::set_num_threads(2);  // LibTorch starts with 1 thread here; the machine has 2 cores
  return ecml::bench::RunBenchmarks(argc, argv);
}
