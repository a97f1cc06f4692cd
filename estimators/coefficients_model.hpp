// Model `coefficients` (the default): the seed's 36 compensation coefficients
// theta = (k, b) of eq. 14-17, estimated as in eq. 19-21 (constraint mode) or against a
// reference tensor (reference mode). Residuals are affine in theta (problem.hpp); the
// internal coordinates are CalibrationProblem's scaled layout x[4 g + p], so every
// estimator sees exactly the problem it saw before models existed. Bounds: `paper`
// (seed eq. 21) besides `none`.
#pragma once

#include "estimators/calibration_model.hpp"

namespace gradcomp {

class CoefficientsModelImpl final : public CalibrationModel {
 public:
  CoefficientsModelImpl();
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return true; }
  bool CoreIsCoefficients() const override { return true; }
  std::vector<std::string> BoundsPresets() const override { return {"paper"}; }
  ParameterBounds BoundsPreset(const std::string& name) const override;
  Eigen::VectorXd ToInternal(const Eigen::VectorXd& p) const override;
  Eigen::VectorXd FromInternal(const Eigen::VectorXd& x) const override;
  Theta ImpliedTheta(const Eigen::VectorXd& p) const override { return p; }
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override { return TrueCoefficients(v).ToTheta(); }

 private:
  std::string name_ = "coefficients", description_;
  std::vector<ModelParameter> parameters_;
};

// The SPEC names of theta: k21_xx ... (k row-major: k_(j+2)1 entry [r][c] is
// "k{j+2}1_{r}{c}"), then b21_x ... (b_(j+2)1 component r).
std::vector<ModelParameter> CoefficientParameters();

}  // namespace gradcomp
