// One training example's gradient, as the trainer takes it (AccumulateExampleGradient): ECML-CT,
// 64-px tiles, the CPU-budget candidates (a dense ±4 px grid + 32 random tiles = 113 pairs),
// bf16 autocast, chunks of 32. graph_pairs 0 takes the two memory-bounded passes (scores without
// a graph, then each chunk again with its graph); 256 keeps one graph (no second forward).
// Args: graph_pairs, intra-op threads. pairs/s = candidates scored forward and backward per second.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "bench_main.h"
#include "ecml/model/energy_net.h"
#include "ecml/train/expected_tile_loss.h"

namespace {

void BM_ExampleGradient(benchmark::State& state) {
  const int graph_pairs = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const int before = torch::get_num_threads();
  torch::set_num_threads(threads);
  ecml::model::ModelSpec spec;
  spec.arch = "ecml-ct";
  spec.mean = {0.1f, 0.4f, 0.4f, 0.4f};
  spec.stdev = {0.3f, 0.2f, 0.2f, 0.2f};
  auto net = ecml::model::CreateEnergyNet(spec, torch::kCPU);
  net->train(true);
  torch::manual_seed(3);
  ecml::train::Example ex;
  ex.dense_radius_px = 4;
  ex.lidar = (torch::rand({1, 64, 64}) > 0.8).to(torch::kFloat32);
  ex.window = torch::rand({3, 64 + 8, 64 + 8});
  ex.random_tiles = torch::rand({32, 3, 64, 64});
  const ecml::train::LossOptions options{ecml::train::Loss::kL1, 32, true, graph_pairs};
  (void)ecml::train::AccumulateExampleGradient(*net, ex, options, 1.0);  // warm-up: oneDNN kernels
  for (auto _ : state) {
    for (auto& p : net->parameters()) p.mutable_grad() = torch::Tensor();
    benchmark::DoNotOptimize(ecml::train::AccumulateExampleGradient(*net, ex, options, 1.0));
  }
  torch::set_num_threads(before);
  state.counters["pairs/s"] = benchmark::Counter(static_cast<double>(ex.candidates()) *
                                                     static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate);
  state.SetLabel(std::string(graph_pairs >= ex.candidates() ? "one graph" : "two passes") + ", threads " +
                 std::to_string(threads));
}

BENCHMARK(BM_ExampleGradient)
    ->ArgsProduct({{0, 256}, {1, 2}})
    ->ArgNames({"graph_pairs", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(6)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  return ecml::bench::RunBenchmarks(argc, argv);
}
