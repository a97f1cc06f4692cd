// The Earth's field along a track from the World Magnetic Model (model/wmm.hpp): a
// simulated vehicle's positions (world NED metres from an origin) and times placed on
// the globe, so that a survey of several kilometres sees the field change as it does.
//
// The placement is the local flat-Earth approximation at the origin's latitude phi0:
//   latitude  = phi0 + north / (M + h0),   longitude = lambda0 + east / ((N + h0) cos phi0),
//   height    = h0 - down,                 date      = date0 + t / (365.25 * 86400 s),
// with M and N the WGS-84 meridian and prime-vertical radii of curvature at phi0. The
// field's X, Y, Z (north, east, down) are taken as the NED components of the origin's
// frame: over a track of L km the local frames turn by about L / 6371 rad (0.09 deg per
// 10 km), which moves a 50,000 nT field's components by up to 80 nT per 10 km without
// changing its intensity.
#pragma once

#include "model/common.hpp"
#include "model/wmm.hpp"

namespace gradcomp {

struct GeographicTrack {
  GeodeticPoint origin;  // where world NED (0, 0, 0) at t = 0 lies, and its date

  // The point of a world NED position (m) at time t (s).
  GeodeticPoint At(const Vec3& position_ned_m, double t_s) const;
  // The World Magnetic Model's field there (north, east, down, nT): the built-in model.
  // InputError when the point is outside the model (a height or date out of range).
  Vec3 FieldNed_nT(const Vec3& position_ned_m, double t_s) const;
  // Throws InputError naming `where` for a point the model cannot evaluate.
  void Validate(const std::string& where) const;
};

}  // namespace gradcomp
