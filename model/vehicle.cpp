#include "model/vehicle.hpp"

#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

std::array<Vec3, 4> Vehicle::Measure(const std::array<Vec3, 4>& true_b_nT,
                                     const Vec3& driver_nT) const {
  std::array<Vec3, 4> out;
  for (int i = 0; i < 4; ++i) out[i] = true_b_nT[i] + K[i] * driver_nT + Bh_nT[i];
  return out;
}

void Vehicle::Validate(const std::string& where) const {
  for (int i = 0; i < 4; ++i) {
    if (!K[i].allFinite() || !Bh_nT[i].allFinite())
      throw InputError(fmt::format("{}: sensor {}: K and Bh_nT must be finite numbers", where, i + 1));
    const double asym = (K[i] - K[i].transpose()).cwiseAbs().maxCoeff();
    if (asym > 1e-12 * std::max(1.0, K[i].cwiseAbs().maxCoeff()))
      throw InputError(fmt::format(
          "{}: K of sensor {} is not symmetric (|K - K^T| max {:.3g}); the induced "
          "coefficient matrix must satisfy K_ij = K_ji (seed eq. 6)",
          where, i + 1, asym));
  }
  if (scalar) {
    const std::size_t columns = TlColumnNames(scalar->design.terms).size();
    if (scalar->coefficients_nT.size() != columns)
      throw InputError(fmt::format("{}: the scalar magnetometer's terms have {} design columns ({}), got {} "
                                   "coefficients",
                                   where, columns, fmt::join(TlColumnNames(scalar->design.terms), ", "),
                                   scalar->coefficients_nT.size()));
    for (double c : scalar->coefficients_nT)
      if (!std::isfinite(c)) throw InputError(fmt::format("{}: the scalar magnetometer's coefficients must be finite", where));
    if (!(scalar->design.bt_scale_nT > 0))
      throw InputError(fmt::format("{}: the scalar magnetometer's bt_scale_nT must be positive", where));
  }
}

Vehicle Lv2013Vehicle() {
  Vehicle v;
  // Seed eq. 22.
  v.K[0] << 0.5, 0.02, 0.03, 0.02, 0.1, 0.005, 0.03, 0.005, 0.2;
  v.K[1] << 0.501, 0.0202, 0.0301, 0.0202, 0.1, 0.005, 0.0301, 0.005, 0.2;
  v.K[2] << 0.5, 0.0202, 0.03, 0.0202, 0.101, 0.0051, 0.03, 0.0051, 0.2;
  v.K[3] << 0.5, 0.02, 0.0303, 0.02, 0.1, 0.0051, 0.0303, 0.0051, 0.202;
  v.Bh_nT[0] = Vec3(4000, 2500, 1800);
  // B_2^h is illegible in the seed. The legible sensors differ from B_1^h by a few
  // nT in two components each (B_3^h - B_1^h = (3, -8, 0), B_4^h - B_1^h = (0, 2, 6)),
  // as K_2, K_3, K_4 differ from K_1 by ~1e-3 in a few entries. We take an offset of
  // the same size in all three components: B_2^h - B_1^h = (5, -3, 3) nT.
  v.Bh_nT[1] = Vec3(4005, 2497, 1803);
  v.Bh_nT[2] = Vec3(4003, 2492, 1800);
  v.Bh_nT[3] = Vec3(4000, 2502, 1806);
  return v;
}

Vehicle VehiclePreset(const std::string& name) {
  if (name == "lv2013") return Lv2013Vehicle();
  throw InputError(fmt::format("unknown vehicle preset '{}'; valid presets: lv2013", name));
}

}  // namespace gradcomp
