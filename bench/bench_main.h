#pragma once
/// The main of ecml's benchmarks: Google Benchmark run with the allocator setting the ecml
/// executable starts with (core/cpu.h: freed large blocks kept for reuse), without which
/// LibTorch's big temporaries are mapped afresh each time and the rates measured are not ecml's.
#include <benchmark/benchmark.h>

#include "ecml/core/cpu.h"

namespace ecml::bench {

inline int RunBenchmarks(int argc, char** argv) {
  ecml::KeepFreedMemoryForReuse();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace ecml::bench
