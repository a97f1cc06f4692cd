# bench: the Google Benchmark suite (issue #6). scripts/bench.sh runs it in release
# mode and writes results/bench/; see bench/README.md.
add_executable(gradcomp_bench
  bench_main.cpp
  bench_common.cpp
  bench_estimators.cpp
  bench_kernels.cpp
  bench_datapath.cpp)
target_link_libraries(gradcomp_bench PRIVATE gradcomp_estimators gradcomp_model benchmark::benchmark
                      gradcomp_warnings)

# Smoke run: every benchmark, small sizes only, one iteration each (GRADCOMP_BENCH_SMOKE),
# so the suite builds and runs in CI and cannot rot. enable_testing() is called by the
# top-level CMakeLists only when the test suite is built.
if(GRADCOMP_BUILD_TESTS)
  add_test(NAME bench_smoke
           COMMAND gradcomp_bench --benchmark_min_time=0.0001 --benchmark_counters_tabular=true)
  set_tests_properties(bench_smoke PROPERTIES LABELS bench ENVIRONMENT GRADCOMP_BENCH_SMOKE=1 TIMEOUT 120)
endif()
