#include "model/dipole.hpp"

namespace gradcomp {

Vec3 DipoleField_nT(const Dipole& d, const Vec3& x_m) {
  const Vec3 r = x_m - d.position_m;
  const double r2 = r.squaredNorm();
  const double rn = std::sqrt(r2);
  const double inv_r3 = 1.0 / (r2 * rn);
  const double mr = d.moment_Am2.dot(r);
  const double scale = kMu0Over4Pi * kTeslaToNanoTesla;
  return scale * (3.0 * mr * r / (r2 * r2 * rn) - d.moment_Am2 * inv_r3);
}

Mat3 DipoleGradient_nT_m(const Dipole& d, const Vec3& x_m) {
  const Vec3 r = x_m - d.position_m;
  const Vec3& m = d.moment_Am2;
  const double r2 = r.squaredNorm();
  const double r5 = r2 * r2 * std::sqrt(r2);
  const double mr = m.dot(r);
  const double scale = kMu0Over4Pi * kTeslaToNanoTesla * 3.0 / r5;
  Mat3 g = mr * Mat3::Identity() + m * r.transpose() + r * m.transpose() -
           (5.0 * mr / r2) * (r * r.transpose());
  return scale * g;
}

Vec3 DipoleField_nT(const std::vector<Dipole>& ds, const Vec3& x_m) {
  Vec3 b = Vec3::Zero();
  for (const auto& d : ds) b += DipoleField_nT(d, x_m);
  return b;
}

Mat3 DipoleGradient_nT_m(const std::vector<Dipole>& ds, const Vec3& x_m) {
  Mat3 g = Mat3::Zero();
  for (const auto& d : ds) g += DipoleGradient_nT_m(d, x_m);
  return g;
}

}  // namespace gradcomp
