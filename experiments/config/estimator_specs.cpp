#include "experiments/config/estimator_specs.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "estimators/registry.hpp"
#include "experiments/config/toml_reader.hpp"

namespace gradcomp {

const std::vector<std::string>& DefaultEstimatorNames() {
  static const std::vector<std::string> names = {
      "lls",           "gls",          "ga",           "ceres",           "ipopt",          "cmaes",         "nlopt:GN_ESCH",
      "nlopt:GN_ISRES", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA", "nlopt:LD_LBFGS", "nlopt:LD_SLSQP"};
  return names;
}

std::vector<EstimatorSpec> BuildEstimatorSpecs(const ExperimentConfig& cfg) {
  const EstimatorRegistry& reg = DefaultRegistry();
  if (cfg.prior && !reg.Contains(cfg.prior->estimator))
    throw InputError(fmt::format("{}: prior.estimator: unknown estimator '{}'; valid names: {}", cfg.file,
                                 cfg.prior->estimator, reg.ValidNamesText()));
  return BuildEstimatorSpecs(cfg.estimators, cfg.file, BoundsOf(cfg.calibration.bounds), cfg.time_budget_s);
}

std::vector<EstimatorSpec> BuildEstimatorSpecs(const EstimatorsConfig& est, const std::string& file,
                                               const Bounds& bounds, double time_budget_s) {
  const EstimatorRegistry& reg = DefaultRegistry();
  const auto& names = est.names.empty() ? DefaultEstimatorNames() : est.names;
  for (const auto& entry : est.options)
    if (std::find(names.begin(), names.end(), entry.first) == names.end())
      throw InputError(fmt::format("{}: [estimators.\"{}\"] has options but '{}' is not in estimators.names",
                                   file, entry.first, entry.first));
  std::vector<EstimatorSpec> specs;
  for (const auto& name : names) {
    if (!reg.Contains(name))
      throw InputError(fmt::format("{}: estimators.names: unknown estimator '{}'; valid names: {}", file, name,
                                   reg.ValidNamesText()));
    const auto estimator = reg.Create(name);  // unknown family members throw here
    for (const auto& s : specs)
      if (s.name == name) throw InputError(fmt::format("{}: estimators.names: '{}' listed twice", file, name));
    EstimatorSpec spec;
    spec.name = name;
    spec.options.bounds = bounds;
    spec.options.time_budget_s = time_budget_s;
    auto it = est.options.find(name);
    if (it != est.options.end()) {
      for (const auto& [k, v] : it->second) {
        const std::string key(k.str());
        const std::string where = fmt::format("{}: estimators.\"{}\".{}", file, name, key);
        std::string text;
        try {
          text = ScalarNodeText(v);
        } catch (const InputError& e) {
          throw InputError(fmt::format("{}: {}", where, e.what()));
        }
        auto number = [&]() {
          auto d = v.value<double>();
          if (!d || !std::isfinite(*d)) throw InputError(where + ": expected a number");
          return *d;
        };
        if (key == "max_iterations") spec.options.max_iterations = static_cast<long long>(number());
        else if (key == "max_evaluations") spec.options.max_evaluations = static_cast<long long>(number());
        else if (key == "time_budget_s") spec.options.time_budget_s = number();
        else if (key == "function_tolerance") spec.options.function_tolerance = number();
        else if (key == "parameter_tolerance") spec.options.parameter_tolerance = number();
        else spec.options.settings.Set(key, text);
      }
    }
    try {
      estimator->CheckOptions(spec.options);  // every setting, typed, without solving
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: [estimators.\"{}\"]: {}", file, name, e.what()));
    }
    specs.push_back(std::move(spec));
  }
  return specs;
}

}  // namespace gradcomp
