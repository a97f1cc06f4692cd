// Coefficients JSON (SPEC): output of calibrate, input of compensate.
#pragma once

#include <array>
#include <string>

#include "estimators/calibration_model.hpp"
#include "estimators/estimator.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

inline constexpr const char* kCoefficientsFormat = "gradcomp-coefficients/1";

struct CoefficientsFile {
  std::array<Vec3, 4> positions_m{};
  Coefficients coefficients;
  std::string mode, estimator, status, message, bounds, source;
  // The calibration model and its parameters (names and values in the model's order
  // and units); k, b above are the coefficients they imply. For the coefficients model
  // the parameters are not written (they are k, b).
  std::string model = "coefficients";
  Eigen::VectorXd parameters;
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
};

std::string CoefficientsToJson(const CoefficientsFile& c);
// Written atomically (temporary file, then rename).
void WriteCoefficients(const std::string& path, const CoefficientsFile& c);
// Throws InputError naming the file and key on a wrong format, shape or value.
CoefficientsFile ReadCoefficients(const std::string& path);
CoefficientsFile ParseCoefficients(const std::string& text, const std::string& source);

}  // namespace gradcomp
