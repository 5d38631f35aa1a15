/// Localize on a 192 x 192 px map with the default ECML-CT (random weights: the cost does not
/// depend on them), exhaustive vs two-stage, heading prior +-10 deg; 2 LibTorch threads.
/// Reports seconds per query (real time) and the pairs scored. The exhaustive search is timed
/// at one heading (+-0 deg): exhaustive +-10 deg scores 21 times as many pairs at the same rate.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <random>

#include "bench_main.h"
#include "ecml/model/energy_net.h"
#include "ecml/localize/localize.h"
#include "ecml/search/posterior.h"

namespace {

using namespace ecml;

struct Fixture {
  std::shared_ptr<model::EnergyNet> net;
  geo::SatelliteMap map;
  PointCloud scan;
  Fixture() {
    torch::set_num_threads(2);
    torch::manual_seed(0);
    net = model::CreateEnergyNet(model::ModelSpec{}, torch::kCPU);
    net->train(false);
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    Image img(3, 192, 192);
    for (float& v : img.data) v = unit(rng);
    map = geo::SatelliteMap::FromImage(std::move(img), 1.83, geo::GeoTransform::NorthUp(0, 0, 1.83), "");
    for (int i = 0; i < 20000; ++i)
      scan.points.push_back(Point{unit(rng) * 120 - 60, unit(rng) * 120 - 60, unit(rng) * 4 - 2, 0});
  }
};

Fixture& Shared() {
  static Fixture f;
  return f;
}

// Args: method (0 exhaustive, 1 two-stage), heading tolerance (deg).
void BM_Localize(benchmark::State& state) {
  Fixture& f = Shared();
  const bev::BevRenderer renderer(model::BevOptionsFor(f.net->spec()));
  search::SearchOptions options;
  options.method = state.range(0) == 0 ? search::SearchMethod::kExhaustive : search::SearchMethod::kTwoStage;
  options.headings = search::HeadingRange{30.0, static_cast<double>(state.range(1))};
  std::size_t pairs = 0;
  for (auto _ : state) {
    const search::SearchResult r = localize::Localize(*f.net, renderer, f.scan, f.map, options);
    pairs = r.pairs_scored;
    benchmark::DoNotOptimize(r.energy);
  }
  state.counters["pairs"] = static_cast<double>(pairs);
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(pairs) * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  state.SetLabel(search::SearchMethodName(options.method) + " +-" + std::to_string(state.range(1)) + " deg");
}

BENCHMARK(BM_Localize)->Args({1, 10})->Args({0, 0})->Args({1, 0})->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

// The posterior of one default query: every pose of a 192-px map (129 x 129 positions) at 21
// headings, 349,461 energies of a surface with a few basins and noise, at temperature 0.75
// (ComputePosterior: probabilities, confidence, moments, the hypotheses' modes).
void BM_Posterior(benchmark::State& state) {
  search::SearchResult r;
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, 0.6f);
  const int side = 129, headings = 21;
  const float basins[4][3] = {{40, 60, 1.0f}, {100, 20, 0.8f}, {70, 110, 0.7f}, {15, 15, 0.5f}};  // x, y, depth
  for (int h = 0; h < headings; ++h)
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        float e = noise(rng);
        for (const auto& b : basins)
          e -= 8.0f * b[2] * std::exp(-((x - b[0]) * (x - b[0]) + (y - b[1]) * (y - b[1])) / 50.0f) *
               std::exp(-std::abs(h - 10) / 4.0f);
        r.scored.push_back(search::ScoredPose{x + 32, y + 32, 20.0 + h, e, 1});
      }
  r.best_index = static_cast<std::size_t>(
      std::min_element(r.scored.begin(), r.scored.end(),
                       [](const search::ScoredPose& a, const search::ScoredPose& b) { return a.energy < b.energy; }) -
      r.scored.begin());
  for (auto _ : state) benchmark::DoNotOptimize(search::ComputePosterior(r, 1.83, 0.75).confidence);
  state.SetLabel(std::to_string(r.scored.size()) + " poses");
}

BENCHMARK(BM_Posterior)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  return ecml::bench::RunBenchmarks(argc, argv);
}
