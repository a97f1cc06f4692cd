// Vehicle interference model (seed eq. 6-8) and its presets.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "model/common.hpp"
#include "model/hard_iron_drift.hpp"
#include "model/sensor_errors.hpp"
#include "model/tolles_lawson.hpp"

namespace gradcomp {

// What drives the induced field K_i B^b of every sensor.
enum class InducedDriver {
  kReferenceTotal,  // B^b = true total field at sensor 1 (seed eq. 13): eq. 14-18 exact
  kEarthOnly,       // B^b = earth field only: model mismatch near a target
};

struct Vehicle {
  std::array<Mat3, 4> K;     // induced coefficient matrices K_i (symmetric, dimensionless)
  std::array<Vec3, 4> Bh_nT; // permanent fields B_i^h in the body frame
  // Eddy-current matrices E_i (seconds): the eddy field at sensor i is E_i dB_1/dt, with
  // dB_1/dt the time derivative of the true field at sensor 1 (body frame). Zero (off)
  // by default; the simulator adds it when nonzero.
  std::array<Mat3, 4> E_s = {Mat3::Zero(), Mat3::Zero(), Mat3::Zero(), Mat3::Zero()};
  bool HasEddyCurrents() const {
    for (const Mat3& e : E_s)
      if (!e.isZero(0.0)) return true;
    return false;
  }

  // A scalar magnetometer beside sensor 1 and the vehicle's interference on it, in the
  // Tolles-Lawson form (model/tolles_lawson.hpp): f = |B_1| + A(b1') coefficients_nT,
  // with A the design built from sensor 1's readings as recorded (noise included), so
  // that the model `tolles-lawson` with the same terms and scale is exact. Off (no f_nT
  // column) when absent.
  struct ScalarMagnetometer {
    TlDesignOptions design;  // terms and Bt_scale
    std::vector<double> coefficients_nT;  // TlColumnNames(design.terms) order
  };
  std::optional<ScalarMagnetometer> scalar;
  // The errors of the four fluxgates as mounted (model/sensor_errors.hpp): sensor i
  // reads M_i B + o_i of the field B at it (interference and eddy field included),
  // before its noise. None by default.
  std::optional<SensorErrorSet> sensor_errors;
  // A permanent field that changes during the recording (model/hard_iron_drift.hpp):
  // added to B_i^h at each sample's time. None by default.
  std::optional<HardIronDrift> hard_iron_drift;
  // Seed eq. 8: B_i' = B_i + K_i B^b + B_i^h.
  std::array<Vec3, 4> Measure(const std::array<Vec3, 4>& true_b_nT, const Vec3& driver_nT) const;

  // Throws InputError naming `where` when a K_i is not symmetric (to 1e-12 relative)
  // or a value is not finite.
  void Validate(const std::string& where) const;
};

// The seed's eq. 22 vehicle. See vehicle.cpp for the choice of B_2^h.
Vehicle Lv2013Vehicle();
// Throws InputError listing the valid names.
Vehicle VehiclePreset(const std::string& name);

}  // namespace gradcomp
