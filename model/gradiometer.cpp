#include "model/gradiometer.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>

namespace gradcomp {

double ConditionNumber(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m);
  const auto& s = svd.singularValues();
  if (!(s[2] > 0.0)) return std::numeric_limits<double>::infinity();
  return s[0] / s[2];
}

double SpectralNorm(const Mat3& m) {
  // sqrt of the largest eigenvalue of m^T m (symmetric 3x3: closed-form solver).
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(m.transpose() * m, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, es.eigenvalues()[2]));
}

Gradiometer Gradiometer::FromPositions(const std::array<Vec3, 4>& positions_m,
                                       double max_condition) {
  Gradiometer g;
  g.positions_m_ = positions_m;
  for (int i = 0; i < 3; ++i) g.A_.row(i) = (positions_m[i + 1] - positions_m[0]).transpose();
  for (const auto& p : positions_m)
    if (!p.allFinite()) throw InputError("sensor positions must be finite numbers");
  g.condition_ = ConditionNumber(g.A_);
  if (!(g.condition_ <= max_condition)) {
    throw InputError(fmt::format(
        "the four sensor positions are coplanar or nearly so: condition number of A "
        "(rows p_i - p_1) is {:.3g}, expected at most {:.3g}",
        g.condition_, max_condition));
  }
  g.a_ = g.A_.transpose().inverse();
  return g;
}

Gradiometer Gradiometer::Trirectangular(double baseline_m) {
  if (!(baseline_m > 0.0) || !std::isfinite(baseline_m))
    throw InputError(fmt::format("baseline_m must be a positive number, got {}", baseline_m));
  return FromPositions({Vec3::Zero(), Vec3(baseline_m, 0, 0), Vec3(0, baseline_m, 0),
                        Vec3(0, 0, baseline_m)});
}

Vec3 Gradiometer::Centroid_m() const {
  return 0.25 * (positions_m_[0] + positions_m_[1] + positions_m_[2] + positions_m_[3]);
}

Mat3 Gradiometer::DifferenceTensor(const std::array<Vec3, 4>& b_nT) const {
  Mat3 delta;
  for (int i = 0; i < 3; ++i) delta.col(i) = b_nT[i + 1] - b_nT[0];
  return delta * a_;
}

}  // namespace gradcomp
