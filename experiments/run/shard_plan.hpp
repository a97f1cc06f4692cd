// The shard plan: the planned cost of each trial and a deterministic split of an
// experiment's trials into N shards of about equal cost.
#pragma once

#include <utility>
#include <vector>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/results/shard.hpp"

namespace gradcomp {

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

}  // namespace gradcomp
