// The estimators of an experiment: names and typed options of one sweep point.
#pragma once

#include <string>
#include <vector>

#include "estimators/estimator.hpp"
#include "experiments/config/config.hpp"

namespace gradcomp {

// The estimators of an experiment when [estimators] names is absent.
const std::vector<std::string>& DefaultEstimatorNames();

struct EstimatorSpec {
  std::string name;
  EstimatorOptions options;  // bounds, budget, tolerances and settings; seed set per trial
};

// Names, bounds and per-estimator options of one sweep point. Generic keys of
// [estimators.NAME]: max_iterations, max_evaluations, time_budget_s,
// function_tolerance, parameter_tolerance; every other key is an estimator setting,
// checked by the estimator (Estimator::CheckOptions) without solving anything.
// Throws InputError for an unknown estimator (prior.estimator too) or an invalid option
// or setting.
std::vector<EstimatorSpec> BuildEstimatorSpecs(const ExperimentConfig& cfg);
// The same from an [estimators] table of any file (the arrays study), with the bounds
// and time budget every spec starts from.
std::vector<EstimatorSpec> BuildEstimatorSpecs(const EstimatorsConfig& est, const std::string& file,
                                               const Bounds& bounds, double time_budget_s);

}  // namespace gradcomp
