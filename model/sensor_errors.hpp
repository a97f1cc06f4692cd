// The errors of a three-axis fluxgate against the body frame (issue 18): scale factors,
// non-orthogonal axes, misalignment and offset. A sensor reads
//   b = M B + o,   M = S N R^T,
// with B the field at the sensor in the body frame (earth, targets and the vehicle's
// interference, seed eq. 8), R the sensor's orthogonal frame in the body frame (a small
// rotation by the vector misalignment_rad), N the non-orthogonal axes in that frame
// (rows: x = (1, 0, 0); y = (sin a_xy, cos a_xy, 0); z = (sin a_xz, sin a_yz,
// sqrt(1 - sin^2 a_xz - sin^2 a_yz))), S = diag(1 + scale) and o the offset (nT).
//
// What the seed's 36 coefficients absorb (tests/model/test_sensor_errors.cpp): with the
// reference driver (seed eq. 13) sensor i reads
//   b_i = M_i (B_i + K_i B_1 + Bh_i) + o_i = A_i B_1 + c_i + M_i dB_i,
//   A_i = M_i (I + K_i),  c_i = M_i Bh_i + o_i,  dB_i = B_i - B_1 (dB_1 = 0).
// Eliminating B_1 = A_1^-1 (b_1 - c_1):
//   b_i = (I + k_i1) b_1 + b_i1 + M_i dB_i,
//   k_i1 = A_i A_1^-1 - I,  b_i1 = c_i - (I + k_i1) c_1   (TrueCoefficients(v, errors)),
// so the compensated difference b_i - b_1 - k_i1 b_1 - b_i1 is M_i dB_i instead of dB_i:
// every error's effect on the earth's and the vehicle's fields is absorbed exactly, and
// what remains, (M_i - I) dB_i, is the errors acting on the field differences
// themselves: the measured tensor distorted by each sensor's scale, axes and
// alignment, a relative error of the size of those errors. No target, no residual.
#pragma once

#include <array>
#include <string>

#include "model/common.hpp"

namespace gradcomp {

struct SensorErrors {
  Vec3 scale = Vec3::Zero();                // S = diag(1 + scale)
  Vec3 nonorthogonality_rad = Vec3::Zero();  // (a_xy, a_xz, a_yz)
  Vec3 misalignment_rad = Vec3::Zero();      // rotation vector of the sensor frame in the body frame
  Vec3 offset_nT = Vec3::Zero();

  // M = S N R^T (above).
  Mat3 Matrix() const;
  // b = M B + o.
  Vec3 Read(const Vec3& body_field_nT) const { return Matrix() * body_field_nT + offset_nT; }
  bool IsZero() const;
  // Throws InputError naming `where` and the quantity: |scale| < 0.5, each
  // non-orthogonality angle and the misalignment angle below 30 degrees, |offset| <=
  // 1e6 nT, all finite.
  void Validate(const std::string& where) const;
};

using SensorErrorSet = std::array<SensorErrors, 4>;

}  // namespace gradcomp
