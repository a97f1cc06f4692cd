// A run's memory, estimated before anything runs (SPEC "gradcomp run": the plan): what
// one trial holds (its data and what its estimators keep per sample) times the trials
// that run at once, against the machine's memory. A run that would not fit is refused
// up front, with the figures, instead of dying midway.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"

namespace gradcomp {

// Bytes one trial of `cfg` holds at its peak: the simulated samples and their
// recording (the test rows twice: sliced for the metrics), the noise-bias tensors of
// the calibration rows, and the largest per-sample hold of any estimator in any mode
// (Estimator::PlannedBytesPerSample). From the sizes of the structures; measured on the
// seed's protocol within 5 % (docs/guide.md, "Large experiments").
double TrialBytes(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs);

// The memory of this machine (bytes): the physical memory, or the control group's
// limit when lower. `source` (if given) says which.
double MachineMemoryBytes(std::string* source = nullptr);

struct MemoryPlan {
  double per_trial_bytes = 0;  // the largest of the points
  int concurrent_trials = 1;   // the threads that run trials at once
  double total_bytes = 0;      // per_trial_bytes x concurrent_trials + the program itself
  double limit_bytes = 0;      // MachineMemoryBytes()
  std::string limit_source;
  std::size_t largest_point = 0;  // the point of per_trial_bytes
};

// threads: as `run --threads` (0: one per core), capped at `trials`.
MemoryPlan PlanMemory(const std::vector<SweepPoint>& points, const std::vector<std::vector<EstimatorSpec>>& specs,
                      long long trials, int threads);

// "memory: about 1.2 MB per trial, 2.4 MB with 2 trials at once (this machine: 23.4 GiB
// physical memory)".
std::string MemoryText(const MemoryPlan& plan);

// InputError when the plan exceeds the machine's memory: the figures, the point, and
// what to change (fewer samples, fewer threads).
void RefuseOverMemory(const MemoryPlan& plan, const std::vector<SweepPoint>& points, const std::string& file);

// "12.5 GB", "830 kB": a byte count for messages (decimal units).
std::string BytesText(double bytes);

}  // namespace gradcomp
