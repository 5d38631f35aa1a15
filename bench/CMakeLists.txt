# Benchmarks: Google Benchmark executables, one per concern (no timed unit tests).
