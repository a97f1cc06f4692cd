#include "experiments/run/memory_plan.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <thread>
#include <unistd.h>

#include "estimators/registry.hpp"
#include "experiments/run/mode_evaluation.hpp"

namespace gradcomp {

namespace {
// What the program holds before any trial (code, libraries, the run database).
constexpr double kProgramBytes = 64e6;
}  // namespace

std::string BytesText(double bytes) {
  static constexpr const char* kUnits[] = {"B", "kB", "MB", "GB", "TB", "PB"};
  int u = 0;
  while (bytes >= 1000 && u < 5) bytes /= 1000, ++u;
  return u == 0 ? fmt::format("{:.0f} B", bytes) : fmt::format("{:.3g} {}", bytes, kUnits[u]);
}

double TrialBytes(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs) {
  const double ncal = cfg.calibration.samples, ntest = cfg.calibration.test_samples;
  const bool scalar = cfg.recording ? cfg.recording->data->has_f : cfg.scenario.vehicle.scalar.has_value();
  // A recording row in memory: t, roll, pitch, yaw, b1x..b4z, gref_*, gtrue_* (and
  // f_nT, fref_nT with a scalar magnetometer).
  const double row_bytes = sizeof(double) * (4 + 12 + 9 + 9 + (scalar ? 2 : 0));
  // Simulated: the samples and their recording, all rows, then the test rows again
  // (the metrics' slice and the localisation's samples). From a file: the data are
  // read once for all trials; a trial slices the test rows.
  const double sample_bytes = cfg.recording ? 0.0 : sizeof(SimulatedSample) + row_bytes;
  const double test_bytes = cfg.recording ? row_bytes : sizeof(SimulatedSample) + row_bytes;
  double bytes = (ncal + ntest) * sample_bytes + ntest * test_bytes + ncal * sizeof(Mat3);
  // The estimators run one after the other: the largest hold counts.
  const EstimatorRegistry& reg = DefaultRegistry();
  double hold = 0;
  for (const TrialMode& m : cfg.calibration.modes) {
    const Mode mode = m.mode;
    const auto model = ModelForMode(*cfg.calibration.model, mode, cfg.scenario);
    for (const EstimatorSpec& s : specs)
      hold = std::max(hold, reg.Create(s.name)->PlannedBytesPerSample(model->SampleResidualCount(mode),
                                                                       model->Dimension()));
  }
  return bytes + ncal * hold;
}

double MachineMemoryBytes(std::string* source) {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  double bytes = pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
  std::string from = "physical memory";
  // A control group (cgroup v2) may allow less than the machine has.
  std::ifstream in("/sys/fs/cgroup/memory.max");
  std::string limit;
  if (in >> limit && limit != "max") {
    char* end = nullptr;
    const double v = std::strtod(limit.c_str(), &end);
    if (end != limit.c_str() && v > 0 && (bytes == 0 || v < bytes)) bytes = v, from = "the control group's memory limit";
  }
  if (source) *source = from;
  return bytes;
}

MemoryPlan PlanMemory(const std::vector<SweepPoint>& points, const std::vector<std::vector<EstimatorSpec>>& specs,
                      long long trials, int threads) {
  MemoryPlan plan;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double b = TrialBytes(points[i].config, specs[i]);
    if (b > plan.per_trial_bytes) plan.per_trial_bytes = b, plan.largest_point = i;
  }
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const long long want = threads > 0 ? threads : cores;
  plan.concurrent_trials = static_cast<int>(std::max(1LL, std::min(want, std::max(1LL, trials))));
  plan.total_bytes = plan.per_trial_bytes * plan.concurrent_trials + kProgramBytes;
  plan.limit_bytes = MachineMemoryBytes(&plan.limit_source);
  return plan;
}

std::string MemoryText(const MemoryPlan& p) {
  return fmt::format("memory: about {} per trial, {} in all with {} trial(s) at once (this machine: {} of {})\n",
                     BytesText(p.per_trial_bytes), BytesText(p.total_bytes), p.concurrent_trials,
                     BytesText(p.limit_bytes), p.limit_source);
}

void RefuseOverMemory(const MemoryPlan& p, const std::vector<SweepPoint>& points, const std::string& file) {
  if (p.limit_bytes <= 0 || p.total_bytes <= p.limit_bytes) return;
  const ExperimentConfig& cfg = points[p.largest_point].config;
  const double fixed = kProgramBytes;
  const double fit = std::floor((p.limit_bytes - fixed) / p.per_trial_bytes);
  throw InputError(fmt::format(
      "{}: the run needs about {} of memory ({} per trial, {} trial(s) at once, calibration.samples = {} and "
      "test_samples = {}{}), more than this machine's {} ({}); reduce calibration.samples or test_samples{}",
      file, BytesText(p.total_bytes), BytesText(p.per_trial_bytes), p.concurrent_trials, cfg.calibration.samples,
      cfg.calibration.test_samples, points.size() > 1 ? fmt::format(" at sweep point {}", p.largest_point + 1) : "",
      BytesText(p.limit_bytes), p.limit_source,
      p.concurrent_trials > 1 && fit >= 1 ? fmt::format(", or run with --threads {}", static_cast<int>(fit)) : ""));
}

}  // namespace gradcomp
