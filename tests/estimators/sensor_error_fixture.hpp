// The seed's vehicle with fluxgate errors of a few tenths of a percent and degree and
// offsets of tens of nT, growing with the sensor's index: the truth of the sensors
// model's tests (scalar and integrated modes).
#pragma once

#include <cstddef>

#include "model/sensor_errors.hpp"
#include "model/vehicle.hpp"

namespace gradcomp::test {

// k_scale scales the vehicle's soft iron K (1: the seed's).
inline Vehicle VehicleWithSensorErrors(double k_scale = 1.0) {
  constexpr double deg = 3.14159265358979323846 / 180.0;
  Vehicle v = Lv2013Vehicle();
  for (auto& k : v.K) k *= k_scale;
  SensorErrorSet e;
  for (int i = 0; i < 4; ++i) {
    const double s = 1.0 + i;
    auto& ei = e[static_cast<std::size_t>(i)];
    ei.scale = Vec3(0.002 * s, -0.001 * s, 0.0015);
    ei.nonorthogonality_rad = Vec3(0.1 * deg * s, -0.05 * deg, 0.08 * deg);
    ei.misalignment_rad = Vec3(0.2 * deg, -0.1 * deg * s, 0.15 * deg);
    ei.offset_nT = Vec3(20.0 * s, -15.0, 10.0 * s);
  }
  v.sensor_errors = e;
  return v;
}

}  // namespace gradcomp::test
