// Magnetic dipole field and its analytic gradient tensor.
#pragma once

#include <vector>

#include "model/common.hpp"

namespace gradcomp {

struct Dipole {
  Vec3 position_m = Vec3::Zero();  // world frame (NED), relative to the survey origin
  Vec3 moment_Am2 = Vec3::Zero();
};

// Field in nT at point x_m of one dipole: mu0/4pi * (3 (m.r) r / r^5 - m / r^3).
Vec3 DipoleField_nT(const Dipole& d, const Vec3& x_m);

// Gradient tensor G[r][c] = dB_r/dx_c in nT/m:
// mu0/4pi * 3/r^5 * ((m.r) I + m r^T + r m^T - 5 (m.r) r r^T / r^2). Symmetric, traceless.
Mat3 DipoleGradient_nT_m(const Dipole& d, const Vec3& x_m);

// Superposition over any number of dipoles.
Vec3 DipoleField_nT(const std::vector<Dipole>& ds, const Vec3& x_m);
Mat3 DipoleGradient_nT_m(const std::vector<Dipole>& ds, const Vec3& x_m);

}  // namespace gradcomp
