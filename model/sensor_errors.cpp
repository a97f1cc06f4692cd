#include "model/sensor_errors.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

Mat3 SensorErrors::Matrix() const {
  const double axy = nonorthogonality_rad[0], axz = nonorthogonality_rad[1], ayz = nonorthogonality_rad[2];
  Mat3 n;
  n << 1.0, 0.0, 0.0,                                //
      std::sin(axy), std::cos(axy), 0.0,             //
      std::sin(axz), std::sin(ayz),
      std::sqrt(1.0 - std::sin(axz) * std::sin(axz) - std::sin(ayz) * std::sin(ayz));
  const double angle = misalignment_rad.norm();
  const Mat3 r = angle > 0 ? Mat3(Eigen::AngleAxisd(angle, misalignment_rad / angle)) : Mat3::Identity();
  return (Vec3::Ones() + scale).asDiagonal() * n * r.transpose();
}

bool SensorErrors::IsZero() const {
  return scale.isZero(0.0) && nonorthogonality_rad.isZero(0.0) && misalignment_rad.isZero(0.0) &&
         offset_nT.isZero(0.0);
}

void SensorErrors::Validate(const std::string& where) const {
  constexpr double kMaxAngle = 30.0 * 3.14159265358979323846 / 180.0;
  const auto fail = [&](const char* what, const char* expected) {
    throw InputError(fmt::format("{}: {}: expected {}", where, what, expected));
  };
  if (!scale.allFinite() || scale.cwiseAbs().maxCoeff() >= 0.5) fail("scale", "scale factor errors with |s| < 0.5");
  if (!nonorthogonality_rad.allFinite() || nonorthogonality_rad.cwiseAbs().maxCoeff() >= kMaxAngle)
    fail("non-orthogonality", "angles below 30 degrees");
  if (!misalignment_rad.allFinite() || misalignment_rad.norm() >= kMaxAngle)
    fail("misalignment", "a rotation below 30 degrees");
  if (!offset_nT.allFinite() || offset_nT.cwiseAbs().maxCoeff() > 1e6) fail("offset", "offsets within 1e6 nT");
}

}  // namespace gradcomp
