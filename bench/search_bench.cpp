/// Localize on a 192 x 192 px map with the default ECML-CT (random weights: the cost does not
/// depend on them), exhaustive vs two-stage, heading prior +-10 deg; 2 LibTorch threads.
/// Reports seconds per query (real time) and the pairs scored. The exhaustive search is timed
/// at one heading (+-0 deg): exhaustive +-10 deg scores 21 times as many pairs at the same rate.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <random>

#include "ecml/model/energy_net.h"
#include "ecml/search/localize.h"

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
    const search::SearchResult r = search::Localize(*f.net, renderer, f.scan, f.map, options);
    pairs = r.pairs_scored;
    benchmark::DoNotOptimize(r.energy);
  }
  state.counters["pairs"] = static_cast<double>(pairs);
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(pairs) * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  state.SetLabel(search::SearchMethodName(options.method) + " +-" + std::to_string(state.range(1)) + " deg");
}

BENCHMARK(BM_Localize)->Args({1, 10})->Args({0, 0})->Args({1, 0})->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
