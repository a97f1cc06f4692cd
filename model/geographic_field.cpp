#include "model/geographic_field.hpp"

#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

namespace {
constexpr double kWgs84A_m = 6378137.0;
constexpr double kWgs84F = 1.0 / 298.257223563;
constexpr double kSecondsPerYear = 365.25 * 86400.0;
}  // namespace

GeodeticPoint GeographicTrack::At(const Vec3& p, double t_s) const {
  const double e2 = kWgs84F * (2.0 - kWgs84F);
  const double phi0 = origin.latitude_deg * kDegToRad;
  const double w = 1.0 - e2 * std::sin(phi0) * std::sin(phi0);
  const double m = kWgs84A_m * (1.0 - e2) / (w * std::sqrt(w));  // meridian radius
  const double n = kWgs84A_m / std::sqrt(w);                       // prime vertical radius
  const double h0_m = origin.height_km * 1000.0;
  GeodeticPoint out;
  out.latitude_deg = origin.latitude_deg + p[0] / (m + h0_m) / kDegToRad;
  out.longitude_deg = origin.longitude_deg + p[1] / ((n + h0_m) * std::cos(phi0)) / kDegToRad;
  out.height_km = origin.height_km - p[2] / 1000.0;
  out.decimal_year = origin.decimal_year + t_s / kSecondsPerYear;
  return out;
}

Vec3 GeographicTrack::FieldNed_nT(const Vec3& position_ned_m, double t_s) const {
  const FieldElements e = MagneticModel::Builtin().Evaluate(At(position_ned_m, t_s));
  return Vec3(e.x_nT, e.y_nT, e.z_nT);
}

void GeographicTrack::Validate(const std::string& where) const {
  if (!(std::fabs(origin.latitude_deg) < 89.0))
    throw InputError(fmt::format("{}.latitude_deg: expected a latitude within (-89, 89) degrees (the flat-Earth "
                                 "placement of the track needs a finite east-west scale)",
                                 where));
  if (!std::isfinite(origin.longitude_deg))
    throw InputError(fmt::format("{}.longitude_deg: expected a finite longitude (degrees)", where));
  try {
    (void)MagneticModel::Builtin().Evaluate(origin);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: the origin is outside the World Magnetic Model: {}", where, e.what()));
  }
}

}  // namespace gradcomp
