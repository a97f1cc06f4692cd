// Compensation coefficients and the compensation formula (seed eq. 14-18).
#pragma once

#include <array>

#include "model/common.hpp"
#include "model/vehicle.hpp"

namespace gradcomp {

inline constexpr int kNumTheta = 36;
using Theta = Eigen::Matrix<double, kNumTheta, 1>;
using KMatrix = Eigen::Matrix<double, 3, 9>;

// k = [k21 k31 k41] (3x9, dimensionless), b = [b21 b31 b41] (3x3, nT, column j is
// b_(j+2)1) - seed eq. 16.
struct Coefficients {
  KMatrix k = KMatrix::Zero();
  Mat3 b_nT = Mat3::Zero();

  // theta: k row-major (27), then b row-major (9) - the SPEC order.
  Theta ToTheta() const;
  static Coefficients FromTheta(const Theta& theta);
};

// Seed eq. 14: k_i1 = (K_i - K_1)(I + K_1)^-1, b_i1 = (B_i^h - B_1^h) - k_i1 B_1^h.
Coefficients TrueCoefficients(const Vehicle& v);

// Seed eq. 17: D = [k21 B1' + b21, k31 B1' + b31, k41 B1' + b41] a.
Mat3 InterferenceTensor(const Coefficients& c, const Vec3& b1_measured_nT, const Mat3& a);

// Seed eq. 18: G^ = G_m - D.
inline Mat3 Compensate(const Mat3& gm, const Coefficients& c, const Vec3& b1_measured_nT,
                       const Mat3& a) {
  return gm - InterferenceTensor(c, b1_measured_nT, a);
}

// The readings with the differential interference removed (seed eq. 17 applied to the
// differences): B_1' as measured, B_i = B_1' + (B_i' - B_1') - (k_i1 B_1' + b_i1), so
// that the difference algorithm on them gives Compensate(G_m, ...). Sensor 1's own
// interference, which the coefficients do not determine, stays in every reading.
std::array<Vec3, 4> CompensateReadings(const std::array<Vec3, 4>& b_nT, const Coefficients& c);

}  // namespace gradcomp
