// The experiment harness: trials of a sweep, every estimator on the same data, results
// committed trial by trial.
#pragma once

#include <string>
#include <vector>

#include "estimators/estimator.hpp"
#include "experiments/results_db.hpp"
#include "experiments/sweep.hpp"

namespace gradcomp {

// The estimators of an experiment when [estimators] names is absent.
const std::vector<std::string>& DefaultEstimatorNames();

struct EstimatorSpec {
  std::string name;
  EstimatorOptions options;  // bounds, budget, tolerances and settings; seed set per trial
};

// Names, bounds and per-estimator options of one sweep point. Generic keys of
// [estimators.NAME]: max_iterations, max_evaluations, time_budget_s,
// function_tolerance, parameter_tolerance; every other key is an estimator setting.
// Throws InputError for an unknown estimator or invalid option.
std::vector<EstimatorSpec> BuildEstimatorSpecs(const ExperimentConfig& cfg);

struct TrialOutput {
  std::vector<TrialRow> rows;
  std::vector<PerSampleRow> per_sample;  // only when asked for (the first trial)
};

// Seeds: the trial's data from DeriveSeed({experiment seed, point, repetition}); each
// estimator's from DeriveSeed({trial seed, hash of its name}). So any row can be rerun
// alone and nothing depends on the order or the thread that ran it.
std::uint64_t TrialSeed(std::uint64_t experiment_seed, long long point, long long repetition);
TrialOutput RunTrial(const SweepPoint& point, long long repetition, const std::vector<EstimatorSpec>& specs,
                     std::size_t per_sample_count);

struct RunOptions {
  std::string out_dir;  // default results/<name>
  int threads = 0;      // 0: all cores
  bool resume = false;
  bool quiet = false;   // no progress output
};

// Runs (or resumes) an experiment; returns the exit status (130 when interrupted).
int RunExperiment(const std::string& experiment_path, const RunOptions& options);

}  // namespace gradcomp
