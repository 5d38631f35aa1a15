/// BEV rendering throughput: one HDL-64E-sized scan (120k points) per iteration.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "bench_main.h"
#include "ecml/bev/bev_renderer.h"

namespace {

ecml::PointCloud RandomScan(std::size_t n) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> xy(-80.f, 80.f), z(-2.f, 3.f), in(0.f, 1.f);
  ecml::PointCloud c;
  for (std::size_t i = 0; i < n; ++i) c.points.push_back({xy(rng), xy(rng), z(rng), in(rng)});
  return c;
}

void BM_RenderOccupancy(benchmark::State& state) {
  const auto scan = RandomScan(120000);
  const ecml::bev::BevRenderer r;
  double heading = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(r.Render(scan, heading));
    heading += 0.01;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderOccupancy)->Unit(benchmark::kMillisecond);

void BM_RenderFourChannelsGroundPlane(benchmark::State& state) {
  const auto scan = RandomScan(120000);
  ecml::bev::BevOptions o;
  o.channels = {ecml::bev::BevChannel::kOccupancy, ecml::bev::BevChannel::kMaxHeight,
                ecml::bev::BevChannel::kIntensity, ecml::bev::BevChannel::kDensity};
  o.height_reference = ecml::bev::HeightReference::kGroundPlane;
  const ecml::bev::BevRenderer r(o);
  for (auto _ : state) benchmark::DoNotOptimize(r.Render(scan, 0.3));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderFourChannelsGroundPlane)->Unit(benchmark::kMillisecond);

/// The ground plane alone, on a scan whose returns are mostly ground near the sensor, as a
/// spinning lidar's are (100k points, 70% of them on a slightly tilted road within 30 m).
void BM_EstimateGroundPlane(benchmark::State& state) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> r(2.f, 30.f), a(-3.1416f, 3.1416f), noise(-0.03f, 0.03f);
  ecml::PointCloud scan = RandomScan(30000);
  for (int i = 0; i < 70000; ++i) {
    const float d = r(rng), t = a(rng), x = d * std::cos(t), y = d * std::sin(t);
    scan.points.push_back({x, y, -1.73f + 0.02f * x + noise(rng), 0.5f});
  }
  for (auto _ : state) benchmark::DoNotOptimize(ecml::bev::EstimateGroundPlane(scan));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EstimateGroundPlane)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) { return ecml::bench::RunBenchmarks(argc, argv); }
