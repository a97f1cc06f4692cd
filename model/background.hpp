// Background (earth) field and attitude rotations.
#pragma once

#include "model/common.hpp"

namespace gradcomp {

struct Attitude {
  double roll_deg = 0.0, pitch_deg = 0.0, yaw_deg = 0.0;
};

// Body-to-NED rotation, aerospace z-y-x order: R = Rz(yaw) Ry(pitch) Rx(roll).
Mat3 BodyToNed(const Attitude& att);
// Inverse of BodyToNed for a rotation matrix (roll in (-180,180], pitch in [-90,90]).
Attitude AttitudeFromRotation(const Mat3& body_to_ned);

struct EarthField {
  double intensity_nT = 50000.0;
  double inclination_deg = 60.0;  // positive down
  double declination_deg = 0.0;   // positive east of north

  // North, east, down components in nT.
  Vec3 Ned_nT() const;
};

}  // namespace gradcomp
