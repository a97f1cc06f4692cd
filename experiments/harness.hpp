// The experiment harness: trials of a sweep, every estimator on the same data, results
// committed trial by trial.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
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

// --shard I/N: the I-th (1-based) of N slices of an experiment's trial list.
struct ShardSpec {
  int index = 0, count = 0;  // count 0: not sharded
  bool active() const { return count > 0; }
  std::string Text() const;  // "I/N"
};
// Reads "I/N" with 1 <= I <= N; throws InputError naming `what` otherwise.
ShardSpec ParseShard(const std::string& text, const std::string& what = "--shard");

// Planned cost of one trial of a sweep point (simulation, statistics and every
// estimator of every mode, each capped by its time budget), in microseconds of a
// nominal core; an integer so that every process computes the same shard plan.
long long PlannedTrialMicros(const ExperimentConfig& point_config, const std::vector<EstimatorSpec>& specs);

// Longest-processing-time-first: trials by planned cost, largest first (ties: input
// order), each to the shard with the smallest planned load so far (ties: lowest
// index). Returns the 0-based shard of each trial, in input order. Deterministic.
std::vector<int> AssignShards(const std::vector<long long>& cost_us, int count);

// Every trial (point, repetition) of an experiment in order, with its planned cost.
struct TrialPlan {
  std::vector<std::pair<long long, long long>> trials;
  std::vector<long long> cost_us;
};
TrialPlan PlanTrials(const std::vector<SweepPoint>& points, const std::vector<std::vector<EstimatorSpec>>& specs,
                     long long repetitions);

// The trials (point, repetition) of one shard of an experiment, in trial order: the
// plan is AssignShards over PlanTrials.
std::vector<std::pair<long long, long long>> ShardTrials(const std::vector<SweepPoint>& points,
                                                         const std::vector<std::vector<EstimatorSpec>>& specs,
                                                         long long repetitions, const ShardSpec& shard);

struct RunOptions {
  std::string out_dir;  // default results/<name>, results/<name>-shard-I-of-N with a shard
  int threads = 0;      // 0: all cores
  bool resume = false;
  bool quiet = false;   // no progress output
  ShardSpec shard;      // not active: every trial
};

// The default output directory of a run.
std::string DefaultRunDir(const std::string& name, const ShardSpec& shard);

// An exclusive advisory lock (flock) on DIR/.lock, held for the object's life.
// Throws InputError when another process holds it.
class DirLock {
 public:
  explicit DirLock(const std::string& dir);
  ~DirLock();
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

// Run metadata shared by a run and a merge: what the run database records.
std::string NowIso();
std::string HostName();
std::string BackendVersionsJson();  // the estimator back-ends' and libraries' versions

// DIR/manifest.json of a run directory from its database (SPEC "Results"): the
// resolved experiment, version, git commit, compiler, library versions, host,
// start/end time, thread count (null for a merge), and `extra` merged in.
void WriteManifest(const std::string& dir, const ResultsDb& db, const nlohmann::json& threads,
                   const std::string& end_time, const nlohmann::json& extra);

// An experiment ready to run: loaded, its sweep expanded, every estimator's options
// built and checked (each estimator tried once on a tiny problem, so that a bad
// setting is an InputError before anything runs).
struct PreparedExperiment {
  ExperimentConfig cfg;
  std::vector<SweepPoint> points;
  std::vector<std::vector<EstimatorSpec>> specs;  // per point
};
PreparedExperiment PrepareExperiment(const std::string& experiment_path);

// The plan of a run as text (gradcomp run --dry-run): trials and planned cost in all,
// and per shard when shard is active.
std::string PlanText(const PreparedExperiment& experiment, const ShardSpec& shard);

// Runs (or resumes) an experiment; returns the exit status (130 when interrupted).
int RunExperiment(const std::string& experiment_path, const RunOptions& options);

}  // namespace gradcomp
