// Geometry of a four-sensor gradiometer and the difference algorithm (seed eq. 3-5).
#pragma once

#include <array>

#include "model/common.hpp"

namespace gradcomp {

class Gradiometer {
 public:
  // Throws InputError when the four positions are coplanar or nearly so
  // (condition number of A above max_condition), reporting the condition number.
  static Gradiometer FromPositions(const std::array<Vec3, 4>& positions_m,
                                   double max_condition = 1e6);
  // Sensor 1 at the origin, sensors 2, 3, 4 at d*x, d*y, d*z.
  static Gradiometer Trirectangular(double baseline_m);

  const std::array<Vec3, 4>& positions_m() const { return positions_m_; }
  // A: rows p_i - p_1, i = 2, 3, 4 (seed eq. 3), in m.
  const Mat3& DifferenceMatrix() const { return A_; }
  // a = (A^T)^-1 (seed eq. 5), in 1/m.
  const Mat3& a() const { return a_; }
  double Condition() const { return condition_; }
  Vec3 Centroid_m() const;

  // Seed eq. 5: G = [B21 B31 B41] a, with Bi1 = Bi - B1 as columns.
  Mat3 DifferenceTensor(const std::array<Vec3, 4>& b_nT) const;

 private:
  std::array<Vec3, 4> positions_m_;
  Mat3 A_, a_;
  double condition_ = 0.0;
};

// Condition number (2-norm) of a 3x3 matrix; infinity when singular.
double ConditionNumber(const Mat3& m);
// Spectral norm (largest singular value) of a 3x3 matrix: the seed's Table 1 norm.
double SpectralNorm(const Mat3& m);

}  // namespace gradcomp
