#include "experiments/run/shard_plan.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

#include "estimators/registry.hpp"

namespace gradcomp {

long long PlannedTrialMicros(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs) {
  // Nominal per-sample costs (results/bench): simulation ~0.55 us, statistics,
  // identifiability and test-set metrics ~0.2 us per sample and mode.
  const double ncal = cfg.calibration.samples, ntest = cfg.calibration.test_samples;
  double seconds = 5.5e-7 * (ncal + ntest);
  const EstimatorRegistry& reg = DefaultRegistry();
  for (std::size_t m = 0; m < cfg.calibration.modes.size(); ++m) {
    seconds += 2e-7 * (ncal + ntest) + 1e-4;
    for (const auto& spec : specs) {
      const double planned = reg.Create(spec.name)->PlannedSeconds(cfg.calibration.samples, spec.options);
      seconds += std::min(std::max(planned, 0.0), spec.options.time_budget_s) + 5e-8 * ntest;
    }
  }
  return std::max<long long>(1, std::llround(seconds * 1e6));
}

std::vector<int> AssignShards(const std::vector<long long>& cost_us, int count) {
  if (count < 1) throw std::invalid_argument("AssignShards: count must be >= 1");
  std::vector<std::size_t> order(cost_us.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost_us[a] > cost_us[b]; });
  std::vector<long long> load(static_cast<std::size_t>(count), 0);
  std::vector<int> shard(cost_us.size(), 0);
  for (std::size_t i : order) {
    const auto least = std::min_element(load.begin(), load.end());  // first of the smallest
    shard[i] = static_cast<int>(least - load.begin());
    *least += cost_us[i];
  }
  return shard;
}

TrialPlan PlanTrials(const std::vector<SweepPoint>& points, const std::vector<std::vector<EstimatorSpec>>& specs,
                     long long repetitions) {
  TrialPlan plan;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const long long c = PlannedTrialMicros(points[p].config, specs[p]);
    for (long long r = 0; r < repetitions; ++r) {
      plan.trials.emplace_back(static_cast<long long>(p), r);
      plan.cost_us.push_back(c);
    }
  }
  return plan;
}

std::vector<std::pair<long long, long long>> ShardTrials(const std::vector<SweepPoint>& points,
                                                         const std::vector<std::vector<EstimatorSpec>>& specs,
                                                         long long repetitions, const ShardSpec& shard) {
  TrialPlan plan = PlanTrials(points, specs, repetitions);
  if (!shard.active()) return std::move(plan.trials);
  const std::vector<int> assigned = AssignShards(plan.cost_us, shard.count);
  std::vector<std::pair<long long, long long>> mine;
  for (std::size_t i = 0; i < plan.trials.size(); ++i)
    if (assigned[i] == shard.index - 1) mine.push_back(plan.trials[i]);
  return mine;
}

}  // namespace gradcomp
