// Background (earth) field and attitude rotations.
#pragma once

#include <optional>

#include "model/common.hpp"
#include "model/geographic_field.hpp"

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

  // Set: the World Magnetic Model along the track (model/geographic_field.hpp), and
  // intensity, inclination and declination above are its values at the origin.
  std::optional<GeographicTrack> wmm;

  // A constant field of that intensity (nT), inclination and declination (deg).
  static EarthField Constant(double intensity, double inclination, double declination) {
    EarthField e;
    e.intensity_nT = intensity, e.inclination_deg = inclination, e.declination_deg = declination;
    return e;
  }

  // North, east, down components in nT (with the model: at the origin).
  Vec3 Ned_nT() const;
  // The field at a world NED position (m) and time (s): the model's there, else Ned_nT().
  Vec3 NedAt_nT(const Vec3& position_ned_m, double t_s) const {
    return wmm ? wmm->FieldNed_nT(position_ned_m, t_s) : Ned_nT();
  }
};

}  // namespace gradcomp
