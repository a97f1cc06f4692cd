// The experiment as a run uses it (SPEC "Run directory", manifest.json's
// "effective_experiment"): every value the file gave and every default it did not, in
// one JSON object, so that a run's setup can be read without knowing the defaults.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "experiments/config/config.hpp"
#include "experiments/config/estimator_specs.hpp"

namespace gradcomp {

// cfg: the experiment as read (sweep values not applied: the file's [sweep] is listed
// as it is); specs: its estimators with their options (BuildEstimatorSpecs(cfg)).
// Estimator settings the file did not give are listed with the estimator's documented
// default (its settings table).
nlohmann::json EffectiveExperimentJson(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs);

}  // namespace gradcomp
