#include "model/background.hpp"

#include <algorithm>
#include <cmath>

namespace gradcomp {

Mat3 BodyToNed(const Attitude& att) {
  const double cr = std::cos(att.roll_deg * kDegToRad), sr = std::sin(att.roll_deg * kDegToRad);
  const double cp = std::cos(att.pitch_deg * kDegToRad), sp = std::sin(att.pitch_deg * kDegToRad);
  const double cy = std::cos(att.yaw_deg * kDegToRad), sy = std::sin(att.yaw_deg * kDegToRad);
  Mat3 rx, ry, rz;
  rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  rz << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  return rz * ry * rx;
}

Attitude AttitudeFromRotation(const Mat3& r) {
  Attitude a;
  a.pitch_deg = std::asin(std::clamp(-r(2, 0), -1.0, 1.0)) / kDegToRad;
  a.roll_deg = std::atan2(r(2, 1), r(2, 2)) / kDegToRad;
  a.yaw_deg = std::atan2(r(1, 0), r(0, 0)) / kDegToRad;
  return a;
}

Vec3 EarthField::Ned_nT() const {
  const double inc = inclination_deg * kDegToRad, dec = declination_deg * kDegToRad;
  return intensity_nT * Vec3(std::cos(inc) * std::cos(dec), std::cos(inc) * std::sin(dec),
                             std::sin(inc));
}

}  // namespace gradcomp
