// A synthetic Tolles-Lawson recording with known coefficients, for the estimator tests:
// a vehicle turning through every heading (one turn per 40 s) with pitch (+-5 deg,
// 0.3 Hz) and roll (+-8 deg, 0.17 Hz) oscillations in a 50 000 nT field of 60 deg
// inclination, sampled at 10 Hz; sensor 1 reads the body-frame field b, the scalar
// magnetometer f = |B| + A(b) coef (+ seeded white noise), A the MagNav.jl design of
// Tolles and Lawson's classic 16 terms, permanent, induced5 and eddy8 (Bt_scale
// 50 000 nT). In a uniform field MagNav.jl's default 18 terms are degenerate:
// sum_i c_i B_i / S = |B| / S is constant (filtered to zero) and sum_i c_i dB_i = 0.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "model/common.hpp"
#include "model/recording.hpp"
#include "model/rng.hpp"
#include "model/tolles_lawson.hpp"

namespace gradcomp::test {

struct TlDataset {
  Recording rec;
  Eigen::VectorXd truth;  // 16 coefficients, MagNav.jl's order, nT
};

inline const char* kTlTerms = "permanent,induced5,eddy8";

inline Eigen::VectorXd TlTruth() {
  Eigen::VectorXd c(16);
  c << 12.0, -7.5, 3.0,                              // permanent
      -9.0, 4.0, 2.5, 6.0, -3.0,                     // induced5: xx xy xz yy yz
      40.0, -25.0, 10.0, 15.0, 60.0, -30.0, 5.0, -12.0;  // eddy8
  return c;
}

inline TlDataset MakeTlDataset(std::size_t n, double sigma_nT = 0.0, std::uint64_t seed = 17) {
  TlDataset d;
  d.truth = TlTruth();
  Recording& r = d.rec;
  r.source = "synthetic-tl";
  r.rows = n;
  r.sensors = 1;
  r.has_t = r.has_f = true;
  r.b_nT.assign(12 * n, std::numeric_limits<double>::quiet_NaN());
  const double inc = 60.0 * kDegToRad;
  const Vec3 earth(50000.0 * std::cos(inc), 0.0, 50000.0 * std::sin(inc));  // NED
  Eigen::VectorXd bx(static_cast<Eigen::Index>(n)), by(bx.size()), bz(bx.size());
  for (std::size_t s = 0; s < n; ++s) {
    const double t = 0.1 * static_cast<double>(s);
    const double yaw = 2 * kPi * t / 40.0, pitch = 5.0 * kDegToRad * std::sin(2 * kPi * 0.3 * t),
                 roll = 8.0 * kDegToRad * std::sin(2 * kPi * 0.17 * t + 1.0);
    const Mat3 rot = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                      Eigen::AngleAxisd(roll, Vec3::UnitX()))
                         .toRotationMatrix();  // body -> NED
    const Vec3 b = rot.transpose() * earth;
    for (int k = 0; k < 3; ++k) r.b_nT[12 * s + static_cast<std::size_t>(k)] = b[k];
    const auto i = static_cast<Eigen::Index>(s);
    bx[i] = b.x(), by[i] = b.y(), bz[i] = b.z();
    r.t_s.push_back(t);
  }
  TlDesignOptions design;
  design.terms = ParseTlTerms(kTlTerms);
  const Eigen::VectorXd tl = TlDesignMatrix(bx, by, bz, design) * d.truth;
  Rng rng(seed);
  for (std::size_t s = 0; s < n; ++s)
    r.f_nT.push_back(earth.norm() + tl[static_cast<Eigen::Index>(s)] + sigma_nT * rng.Normal());
  return d;
}

}  // namespace gradcomp::test
