#include "estimators/eddy_model.hpp"

#include <Eigen/LU>
#include <fmt/format.h>

#include "estimators/coefficients_model.hpp"

namespace gradcomp {

namespace {
constexpr const char* kAxis = "xyz";
constexpr double kScaleE_s = 1e-4;
// Parameter index of e_(j+2)1[r][c]: 36 + 9 r + 3 j + c; internal index of the same
// (group g = 3 r + j, component c): 36 + 3 g + c, the same number.
int EIndex(int j, int r, int c) { return kNumTheta + 9 * r + 3 * j + c; }
}  // namespace

EddyModelImpl::EddyModelImpl()
    : description_("the coefficients plus eddy currents e_j dB1'/dt (27 more linear unknowns, seconds); needs t; "
                   "bounds none"),
      parameters_(CoefficientParameters()) {
  parameters_.resize(kDimension);
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j)
      for (int c = 0; c < 3; ++c)
        parameters_[EIndex(j, r, c)] = {fmt::format("e{}1_{}{}", j + 2, kAxis[r], kAxis[c]), "s", kScaleE_s, -0.01,
                                        0.01};
}

Eigen::VectorXd EddyModelImpl::ToInternal(const Eigen::VectorXd& p) const {
  Eigen::VectorXd x(kDimension);
  x.head<kNumTheta>() = CalibrationProblem::ToInternal(Theta(p.head<kNumTheta>()));
  x.tail<27>() = p.tail<27>() / kScaleE_s;
  return x;
}

Eigen::VectorXd EddyModelImpl::FromInternal(const Eigen::VectorXd& x) const {
  Eigen::VectorXd p(kDimension);
  p.head<kNumTheta>() = CalibrationProblem::FromInternal(Vector36(x.head<kNumTheta>()));
  p.tail<27>() = x.tail<27>() * kScaleE_s;
  return p;
}

void EddyModelImpl::CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r,
                                  double* jac) const {
  // m_g = X_g^T phi~ + sum_c e~[g][c] rate~_c, g = 3 r + j; r = y - C m.
  const CalibrationProblem& lp = p.linear();
  const int n = lp.residuals_per_sample();
  const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(z);
  const Eigen::Map<const Eigen::Matrix<double, 3, 9>> Ez(z + kNumTheta);
  const Eigen::Vector4d f = lp.Phi(s);
  const Vec3 rate = p.Rate(s) * kScaleE_s;
  const Eigen::Matrix<double, 9, 1> m = X.transpose() * f + Ez.transpose() * rate;
  const Eigen::Matrix<double, 9, 1> y = lp.Y(s);
  const auto& c = lp.C();
  for (int i = 0; i < n; ++i) r[i] = y[i] - c.row(i).dot(m);
  if (jac) {
    for (int i = 0; i < n; ++i)
      for (int g = 0; g < 9; ++g) {
        for (int q = 0; q < 4; ++q) jac[i * kDimension + 4 * g + q] = -c(i, g) * f[q];
        for (int q = 0; q < 3; ++q) jac[i * kDimension + kNumTheta + 3 * g + q] = -c(i, g) * rate[q];
      }
  }
}

Eigen::Matrix<double, 3, 9> EddyModelImpl::EddyMatrix(const Eigen::VectorXd& p) {
  Eigen::Matrix<double, 3, 9> e;
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j)
      for (int c = 0; c < 3; ++c) e(r, 3 * j + c) = p[EIndex(j, r, c)];
  return e;
}

Mat3 EddyModelImpl::Compensate(const Eigen::VectorXd& p, const Mat3& gm, const Vec3& b1, const Vec3& rate,
                               const Mat3& a) const {
  const Coefficients coeffs = Coefficients::FromTheta(ImpliedTheta(p));
  const Eigen::Matrix<double, 3, 9> e = EddyMatrix(p);
  Mat3 m;
  for (int j = 0; j < 3; ++j)
    m.col(j) = coeffs.k.block<3, 3>(0, 3 * j) * b1 + coeffs.b_nT.col(j) + e.block<3, 3>(0, 3 * j) * rate;
  return gm - m * a;
}

Eigen::VectorXd EddyModelImpl::TrueParameters(const Vehicle& v) const {
  Eigen::VectorXd p(kDimension);
  p.head<kNumTheta>() = TrueCoefficients(v).ToTheta();
  const Mat3 w = (Mat3::Identity() + v.K[0]).inverse();
  for (int j = 0; j < 3; ++j) {
    const Mat3 e = (v.E_s[j + 1] - v.E_s[0]) * w;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) p[EIndex(j, r, c)] = e(r, c);
  }
  return p;
}

const CalibrationModel& EddyModel() {
  static const EddyModelImpl m;
  return m;
}

}  // namespace gradcomp
