#include "estimators/coefficients_model.hpp"

#include <fmt/format.h>

namespace gradcomp {

namespace {
constexpr const char* kAxis = "xyz";
}

std::vector<ModelParameter> CoefficientParameters() {
  // theta[9 r + 3 j + c] = k_(j+2)1[r][c]; theta[27 + 3 r + j] = b_(j+2)1[r] (SPEC).
  const Bounds wide = Bounds::WideBox();
  std::vector<ModelParameter> ps(kNumTheta);
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j) {
      for (int c = 0; c < 3; ++c) {
        const int i = 9 * r + 3 * j + c;
        ps[i] = {fmt::format("k{}1_{}{}", j + 2, kAxis[r], kAxis[c]), "1", kScaleK, wide.lower[i], wide.upper[i]};
      }
      const int i = 27 + 3 * r + j;
      ps[i] = {fmt::format("b{}1_{}", j + 2, kAxis[r]), "nT", kScaleB_nT, wide.lower[i], wide.upper[i]};
    }
  return ps;
}

CoefficientsModelImpl::CoefficientsModelImpl()
    : description_("the seed's 36 compensation coefficients k, b (eq. 14-17), affine; bounds paper or none"),
      parameters_(CoefficientParameters()) {}

ParameterBounds CoefficientsModelImpl::BoundsPreset(const std::string& name) const {
  if (name == "paper") {
    const Bounds b = Bounds::Paper();
    return ParameterBounds{b.lower, b.upper};
  }
  return CalibrationModel::BoundsPreset(name);
}

Eigen::VectorXd CoefficientsModelImpl::ToInternal(const Eigen::VectorXd& p) const {
  return CalibrationProblem::ToInternal(Theta(p));
}

Eigen::VectorXd CoefficientsModelImpl::FromInternal(const Eigen::VectorXd& x) const {
  return CalibrationProblem::FromInternal(Vector36(x));
}

const CalibrationModel& CoefficientsModel() {
  static const CoefficientsModelImpl m;
  return m;
}

}  // namespace gradcomp
