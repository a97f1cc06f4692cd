// gradcomp_bench: the Google Benchmark suite of issue #6 (see bench/README.md).
// Exits non-zero when a benchmark reported an error, so the ctest smoke run fails.
#include <fmt/format.h>

#include "bench/bench_common.hpp"
#include "estimators/registry.hpp"

int main(int argc, char** argv) {
  using namespace gradcomp::bench;
  RegisterDataPathBenchmarks();
  RegisterKernelBenchmarks();
  RegisterEstimatorBenchmarks();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::AddCustomContext("gradcomp_smoke", SmokeMode() ? "1" : "0");
  benchmark::AddCustomContext("gradcomp_block_rows", fmt::format("{}", SimulatedBlockRows()));
  for (const auto& [name, version] : gradcomp::BackendVersions())
    benchmark::AddCustomContext("backend_" + name, version);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (FailureCount() > 0) {
    fmt::print(stderr, "gradcomp_bench: {} benchmark(s) failed\n", FailureCount());
    return 1;
  }
  return 0;
}
