// Shared data and run settings of the benchmark suite (issue #6).
//
// Data: one scenario (the lv2013 vehicle, a trirectangular 1 m array, one dipole
// target, random attitudes, 1 nT noise), simulated once per process and cached.
// Recordings longer than the simulated block repeat the block: the throughput of
// the data path and of the O(m) accumulation does not depend on the values, and
// simulating 10^6 samples would dominate the suite's setup time.
//
// Smoke mode (environment GRADCOMP_BENCH_SMOKE=1, read when the benchmarks are
// registered): only the small sizes are registered, every benchmark runs exactly
// one iteration and the estimators get a 20 ms time budget, so that the whole
// suite runs in seconds. This is what ctest's bench_smoke runs.
#pragma once

#include <benchmark/benchmark.h>
#include <cstddef>
#include <string>
#include <vector>

#include "model/gradiometer.hpp"
#include "model/recording.hpp"
#include "model/simulator.hpp"

namespace gradcomp::bench {

bool SmokeMode();

// The benchmark scenario (see above) and its array.
const Scenario& BenchScenario();
const Gradiometer& BenchGradiometer();
inline constexpr std::uint64_t kBenchSeed = 2013;

// Rows simulated for real: 50 000 (500 in smoke mode). Larger recordings repeat them.
std::size_t SimulatedBlockRows();
// The simulated block (samples and recording), cached.
const std::vector<SimulatedSample>& BlockSamples();
const Recording& BlockRecording();
// A recording of `rows` rows (the block repeated and cut), cached per size.
const Recording& RepeatedRecording(std::size_t rows);
// `rows` samples (the block repeated and cut), for the CSV writer. Not cached.
std::vector<SimulatedSample> RepeatedSamples(std::size_t rows);

// Full runs: at least `min_time_s` of measurement (one iteration when a single
// iteration takes longer). Smoke runs: exactly one iteration.
void ApplyRunSettings(benchmark::internal::Benchmark* b, double min_time_s);

// Reports an error on the benchmark and counts it: main() exits non-zero when any
// benchmark failed, so the smoke test catches it.
void Fail(benchmark::State& state, const std::string& message);
int FailureCount();

// Registration of each part of the suite (called from main before Initialize).
void RegisterEstimatorBenchmarks();
void RegisterKernelBenchmarks();
void RegisterDataPathBenchmarks();

}  // namespace gradcomp::bench
