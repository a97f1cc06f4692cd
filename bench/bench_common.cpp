#include "bench/bench_common.hpp"

#include <cstdlib>
#include <map>
#include <memory>

#include "model/vehicle.hpp"

namespace gradcomp::bench {

bool SmokeMode() {
  static const bool smoke = [] {
    const char* v = std::getenv("GRADCOMP_BENCH_SMOKE");
    return v != nullptr && *v != '\0' && std::string(v) != "0";
  }();
  return smoke;
}

const Scenario& BenchScenario() {
  static const Scenario sc = [] {
    Scenario s;
    s.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
    s.vehicle = Lv2013Vehicle();
    s.induced_driver = InducedDriver::kReferenceTotal;
    s.background = EarthField::Constant(50000.0, 60.0, -5.0);
    s.targets = {Dipole{Vec3(0.0, 0.0, 30.0), Vec3(2e4, 1e4, 5e4)}};
    s.trajectory.kind = TrajectoryKind::kRandomAttitude;
    s.trajectory.center_m = Vec3::Zero();
    s.trajectory.spread_m = 4.0;
    s.noise.sigma_nT = 1.0;
    return s;
  }();
  return sc;
}

const Gradiometer& BenchGradiometer() {
  static const Gradiometer g = Gradiometer::FromPositions(BenchScenario().positions_m);
  return g;
}

std::size_t SimulatedBlockRows() { return SmokeMode() ? 500 : 50000; }

const std::vector<SimulatedSample>& BlockSamples() {
  static const std::vector<SimulatedSample> s = Simulate(BenchScenario(), SimulatedBlockRows(), kBenchSeed);
  return s;
}

const Recording& BlockRecording() {
  static const Recording r = ToRecording(BlockSamples(), "bench-block");
  return r;
}

const Recording& RepeatedRecording(std::size_t rows) {
  static std::map<std::size_t, std::unique_ptr<Recording>> cache;
  auto& slot = cache[rows];
  if (!slot) {
    const Recording& block = BlockRecording();
    auto rec = std::make_unique<Recording>();
    rec->source = "bench-repeated";
    rec->rows = rows;
    rec->has_gref = block.has_gref, rec->has_gtrue = block.has_gtrue, rec->has_t = block.has_t,
    rec->has_attitude = block.has_attitude;
    auto fill = [&](const std::vector<double>& in, std::vector<double>& out, std::size_t width) {
      if (in.empty()) return;
      out.resize(rows * width);
      for (std::size_t done = 0; done < rows;) {
        const std::size_t n = std::min(block.rows, rows - done);
        std::copy_n(in.begin(), n * width, out.begin() + static_cast<std::ptrdiff_t>(done * width));
        done += n;
      }
    };
    fill(block.b_nT, rec->b_nT, 12);
    fill(block.gref, rec->gref, 9);
    fill(block.gtrue, rec->gtrue, 9);
    fill(block.t_s, rec->t_s, 1);
    fill(block.attitude, rec->attitude, 3);
    slot = std::move(rec);
  }
  return *slot;
}

std::vector<SimulatedSample> RepeatedSamples(std::size_t rows) {
  const auto& block = BlockSamples();
  std::vector<SimulatedSample> out;
  out.reserve(rows);
  while (out.size() < rows) {
    const std::size_t n = std::min(block.size(), rows - out.size());
    out.insert(out.end(), block.begin(), block.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return out;
}

void ApplyRunSettings(benchmark::internal::Benchmark* b, double min_time_s) {
  if (SmokeMode()) {
    b->Iterations(1);
  } else {
    b->MinTime(min_time_s);
  }
}

namespace {
int g_failures = 0;
}

void Fail(benchmark::State& state, const std::string& message) {
  ++g_failures;
  state.SkipWithError(message.c_str());
}

int FailureCount() { return g_failures; }

}  // namespace gradcomp::bench
