// The calibration use case: one flow under `gradcomp calibrate` and the Python
// module's calibrate. A request names the model and its settings, the mode, the
// array, the rows, the estimator with its options, a prior and sigma; the result is
// what the coefficients file holds, the parameters' names, whether the estimate is
// usable and the line the command prints. Every check, message and number is made
// here, once.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "experiments/results/coefficients_io.hpp"
#include "experiments/usecase/request.hpp"

namespace gradcomp {

struct CalibrationRequest : ModelRequest {
  std::string estimator;
  std::string bounds;  // empty: not given ("none")
  std::optional<std::uint64_t> seed;
  std::optional<long long> max_iterations, max_evaluations;
  std::optional<double> time_budget_s, function_tolerance, parameter_tolerance;
};

struct Calibration {
  CoefficientsFile file;               // what calibrate writes (when usable)
  std::vector<std::string> parameter_names;  // the model's, in its order
  bool usable = false;                 // the estimator's status is usable (IsUsable)
  std::string report;                  // the estimator's brief report (EstimatorSummary::BriefReport)
  std::string failure;                 // !usable: "estimator NAME failed: " and the report
  std::string summary;                 // the line calibrate prints after the solve
};

// Throws InputError (naming file, line, key or option as the request's names spell it)
// for bad input, before anything is solved where it can be told before.
Calibration Calibrate(const CalibrationRequest& request, Reporter& reporter);

// The covariance of a calibration's parameters in the model's order (for the
// coefficients model, theta's in SPEC order); empty when the file has none.
Eigen::MatrixXd ParameterCovariance(const CoefficientsFile& c);
// The parameters in the model's order (theta for the coefficients model).
Eigen::VectorXd ParameterValues(const CoefficientsFile& c);

}  // namespace gradcomp
