/// Simulator throughput: full HDL-64E scans (64 beams x 2118 azimuths) ray cast in a procedural
/// suburb and a town, and the world generation itself.
#include <benchmark/benchmark.h>

#include "bench_main.h"
#include "ecml/sim/lidar_raycaster.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/route_planner.h"

namespace {

const ecml::sim::World& WorldOf(ecml::sim::WorldKind kind) {
  static ecml::sim::World worlds[5];
  ecml::sim::World& w = worlds[static_cast<int>(kind)];
  if (w.dsm.empty()) {
    ecml::sim::ProceduralOptions o;
    o.kind = kind;
    o.size_m = 600;
    o.seed = 1;
    w = ecml::sim::GenerateProceduralWorld(o);
  }
  return w;
}

void BM_ScanHdl64(benchmark::State& state) {
  const auto& world = WorldOf(static_cast<ecml::sim::WorldKind>(state.range(0)));
  const auto route = ecml::sim::RoutePlanner().Plan(world, 50, 3);
  const ecml::sim::LidarRaycaster lidar;
  std::size_t i = 0, points = 0;
  for (auto _ : state) {
    const auto& p = route[i++ % route.size()];
    const auto cloud = lidar.Scan(world, ecml::sim::SensorOnGround(world, p.position, p.heading_rad), i);
    points += cloud.size();
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.counters["points/scan"] = static_cast<double>(points) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ScanHdl64)->Arg(0)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond);

void BM_GenerateSuburb1km(benchmark::State& state) {
  for (auto _ : state) {
    ecml::sim::ProceduralOptions o;
    o.size_m = 1000;
    benchmark::DoNotOptimize(ecml::sim::GenerateProceduralWorld(o).dsm.data.data());
  }
}
BENCHMARK(BM_GenerateSuburb1km)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

int main(int argc, char** argv) { return ecml::bench::RunBenchmarks(argc, argv); }
