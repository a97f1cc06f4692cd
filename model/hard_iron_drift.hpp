// A hard iron that changes during a recording: each sensor's permanent field B_i^h
// (seed eq. 8) plus a ramp from start_s on and a step at step_s,
//   B_i^h(t) = B_i^h + rate_i max(0, t - start_s) + [t >= step_s] step_i,
// the drift of a vehicle's magnetisation over a mission (a power cycle, a knock, a tool
// left aboard) that an online calibration has to follow. The simulator adds it to the
// field at each sensor before the sensors' own errors and noise.
#pragma once

#include <array>
#include <limits>
#include <string>

#include "model/common.hpp"

namespace gradcomp {

struct HardIronDrift {
  double start_s = 0.0;  // the ramp's start
  std::array<Vec3, 4> rate_nT_per_s = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  double step_s = std::numeric_limits<double>::infinity();  // no step unless given
  std::array<Vec3, 4> step_nT = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};

  // The change of sensor i's permanent field at time t (nT).
  Vec3 At(int sensor, double t_s) const;
  // Throws InputError naming `where` for a value that is not finite (start_s, rates,
  // steps; step_s may be +inf: no step).
  void Validate(const std::string& where) const;
};

}  // namespace gradcomp
