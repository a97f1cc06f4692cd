// One trial: a sweep point's data simulated once, every estimator of every mode
// calibrated on it, and the metrics of each calibration on the test set.
#pragma once

#include <cstdint>
#include <vector>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/results/results_db.hpp"

namespace gradcomp {

struct TrialOutput {
  std::vector<TrialRow> rows;
  std::vector<PerSampleRow> per_sample;  // only when asked for (the first trial)
};

// Seeds: the trial's data from DeriveSeed({experiment seed, point, repetition}); each
// estimator's from DeriveSeed({trial seed, hash of its name}). So any row can be rerun
// alone and nothing depends on the order or the thread that ran it.
std::uint64_t TrialSeed(std::uint64_t experiment_seed, long long point, long long repetition);

// The metrics of a row are NaN when its summary is not usable (IsUsable).
TrialOutput RunTrial(const SweepPoint& point, long long repetition, const std::vector<EstimatorSpec>& specs,
                     std::size_t per_sample_count);

}  // namespace gradcomp
