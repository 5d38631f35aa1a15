# Benchmarks: Google Benchmark executables, one per concern (no timed unit tests).
# Run them all with `make bench`; each prints its own table.
function(ecml_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(ecml_bench_${name} ${ARG_SOURCES})
  target_link_libraries(ecml_bench_${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  ecml_strict_warnings(ecml_bench_${name})
endfunction()

ecml_bench(bev SOURCES bev_bench.cpp DEPS ecml_bev)
ecml_bench(sim SOURCES sim_bench.cpp DEPS ecml_sim)
ecml_bench(model SOURCES model_bench.cpp DEPS ecml_model ecml_localize)
ecml_bench(search SOURCES search_bench.cpp DEPS ecml_localize)
ecml_bench(train SOURCES train_bench.cpp DEPS ecml_train)
