// The runner: an experiment's trials on a pool of threads, each committed to the run
// database when done, with progress on stderr and a clean stop on SIGINT/SIGTERM.
#pragma once

#include <string>
#include <vector>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/results/shard.hpp"

namespace gradcomp {

// An experiment ready to run: loaded, its sweep expanded, every estimator's options
// built and checked by the estimators (CheckOptions: typed settings, nothing solved),
// so that a bad setting is an InputError before anything runs.
struct PreparedExperiment {
  ExperimentConfig cfg;
  std::vector<SweepPoint> points;
  std::vector<std::vector<EstimatorSpec>> specs;  // per point
  // The experiment's plausibility warnings (ExperimentConfig::warnings) of the file and
  // of every sweep point, each once, in order.
  std::vector<std::string> warnings;
};
// model: when not empty, calibration.model overridden (run --model).
PreparedExperiment PrepareExperiment(const std::string& experiment_path, const std::string& model = "");

// The plan of a run as text (gradcomp run --dry-run): trials and planned cost in all,
// per shard when shard is active, and the memory estimate (run/memory_plan.hpp) for
// `threads` (0: one per core).
std::string PlanText(const PreparedExperiment& experiment, const ShardSpec& shard, int threads = 0);

// InputError when the run (its shard) would need more memory than the machine has
// (RefuseOverMemory): what RunExperiment checks before it writes anything.
void CheckRunMemory(const PreparedExperiment& experiment, const ShardSpec& shard, int threads);

struct RunOptions {
  std::string out_dir;  // default results/<name>, results/<name>-shard-I-of-N with a shard
  int threads = 0;      // 0: all cores
  bool resume = false;
  bool quiet = false;   // no progress output
  ShardSpec shard;      // not active: every trial
  std::string model;    // not empty: calibration.model overridden (as if the file said it)
};

struct RunResult {
  std::string dir;      // the run directory written
  int exit_status = 0;  // 0, or 128 + signal when interrupted
};

// Runs (or resumes) an experiment. Throws InputError for bad input (nothing run) and
// std::runtime_error when a trial failed internally (the finished trials are kept).
RunResult RunExperiment(const std::string& experiment_path, const RunOptions& options);

}  // namespace gradcomp
