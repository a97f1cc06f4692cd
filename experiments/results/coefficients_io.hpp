// Coefficients JSON (SPEC): output of calibrate, input of compensate.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "estimators/estimator.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

inline constexpr const char* kCoefficientsFormat = "gradcomp-coefficients/1";

struct CoefficientsFile {
  // Absent (zero) for a model without a gradiometer (tolles-lawson): its file holds no
  // positions_m, k, b or mode.
  std::array<Vec3, 4> positions_m{};
  Coefficients coefficients;
  std::string mode, estimator, status, message, bounds, source;
  // The calibration model and its parameters (names and values in the model's order
  // and units); k, b above are the coefficients they imply. For the coefficients model
  // the parameters are not written (they are k, b).
  std::string model = "coefficients";
  // The model's settings (canonical KEY, VALUE; empty for models without settings):
  // the parameters' names and number depend on them (tolles-lawson's terms).
  std::vector<std::pair<std::string, std::string>> model_settings;
  Eigen::VectorXd parameters;  // in the model's order (tolles-lawson: MagNav.jl's column order)
  // A model with its own rows (tolles-lawson): the condition number of its design,
  // the warning said with it (empty: none) and how many rows were fitted.
  bool has_condition_number = false;
  double condition_number = 0.0;
  std::string warning;
  long long rows_fitted = 0;
  // The calibration rows: [first, first + samples) of the source recording.
  long long first = 0;
  long long samples = 0;
  double objective = 0.0;
  int rank = 0;  // identifiable parameters of the model's (36 for the coefficients)
  long long iterations = 0, evaluations = 0;
  double solve_time_s = 0.0;
  // Uncertainty of the identifiable combinations (Cramer-Rao bound, which lls/gls
  // attain): covariance of the projection of theta on the identifiable subspace, SPEC
  // order, physical units. Absent when not computed.
  bool has_uncertainty = false;
  double sigma_nT = 0.0;
  std::string sigma_source;
  Eigen::Matrix<double, 36, 36> covariance = Eigen::Matrix<double, 36, 36>::Zero();
  // Models other than the coefficients: the covariance of their parameters (the
  // model's order and units; empty when not computed), under uncertainty as
  // parameter_covariance.
  Eigen::MatrixXd parameter_covariance;
  // The calibration was a MAP estimate with a prior (calibrate --prior): the prior's
  // file and its rank; the covariance above is then the posterior's.
  std::string prior_source;
  int prior_rank = 0;
  // Read back: what is wrong with a malformed uncertainty (empty: nothing); only a prior
  // needs it (PriorOf refuses with this message), compensate ignores it.
  std::string uncertainty_error;
};

// A coefficients file as a prior (estimators/prior.hpp) for `model`: its parameters
// (theta for the coefficients model) and the covariance of its uncertainty. Throws
// InputError naming the file and the key for another model, other model settings or a
// file without the uncertainty (uncertainty.theta_covariance, or
// uncertainty.parameter_covariance for the other models).
GaussianPrior PriorOf(const CoefficientsFile& c, const CalibrationModel& model, const std::string& path);

// The model of a file, configured by its model_settings. Throws InputError naming the
// key for an unknown model or a bad setting.
std::shared_ptr<const CalibrationModel> ModelOf(const CoefficientsFile& c, const std::string& source = "");

std::string CoefficientsToJson(const CoefficientsFile& c);
// Written atomically (temporary file, then rename).
void WriteCoefficients(const std::string& path, const CoefficientsFile& c);
// Throws InputError naming the file and key on a wrong format, shape or value.
CoefficientsFile ReadCoefficients(const std::string& path);
CoefficientsFile ParseCoefficients(const std::string& text, const std::string& source);

}  // namespace gradcomp
