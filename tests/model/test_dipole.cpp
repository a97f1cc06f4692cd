// Dipole field and gradient tensor against analytic formulas and finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "model/dipole.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::RandomUnit;
using test::RandomVec;
using test::RelErr;

// A random dipole within 10 m of the origin, moment up to ~1e4 A m^2, and an
// evaluation point 3 to 30 m away from it.
struct DipoleCase {
  Dipole d;
  Vec3 x;
};
DipoleCase RandomCase(Rng& rng) {
  DipoleCase c;
  c.d.position_m = RandomVec(rng, 10.0);
  c.d.moment_Am2 = RandomVec(rng, 1e4);
  c.x = c.d.position_m + rng.Uniform(3.0, 30.0) * RandomUnit(rng);
  return c;
}

// Central differences of the field: column c is (B(x + h e_c) - B(x - h e_c)) / 2h.
template <typename Field>
Mat3 CentralDifferenceGradient(const Field& field, const Vec3& x, double h) {
  Mat3 g;
  for (int c = 0; c < 3; ++c) {
    Vec3 e = Vec3::Zero();
    e[c] = h;
    g.col(c) = (field(x + e) - field(x - e)) / (2.0 * h);
  }
  return g;
}

TEST(Dipole, GradientMatchesCentralDifferencesOfField) {
  Rng rng(101);
  for (int trial = 0; trial < 200; ++trial) {
    const DipoleCase c = RandomCase(rng);
    const double r = (c.x - c.d.position_m).norm();
    // Truncation error of central differences is ~ (h/r)^2 * 20/6 relative for an
    // r^-3 field; rounding is ~ eps * r / h. h = 1e-4 r puts both far below 1e-6.
    const double h = 1e-4 * r;
    const Mat3 fd =
        CentralDifferenceGradient([&](const Vec3& p) { return DipoleField_nT(c.d, p); }, c.x, h);
    const Mat3 g = DipoleGradient_nT_m(c.d, c.x);
    EXPECT_LT(RelErr(g, fd), 1e-6) << "trial " << trial << " r " << r;
  }
}

TEST(Dipole, SuperpositionGradientMatchesCentralDifferences) {
  Rng rng(102);
  std::vector<Dipole> ds;
  for (int i = 0; i < 5; ++i) ds.push_back(RandomCase(rng).d);
  const Vec3 x(25.0, -30.0, 20.0);  // at least ~25 m from every dipole
  double rmin = 1e9;
  for (const auto& d : ds) rmin = std::min(rmin, (x - d.position_m).norm());
  const Mat3 fd =
      CentralDifferenceGradient([&](const Vec3& p) { return DipoleField_nT(ds, p); }, x, 1e-4 * rmin);
  EXPECT_LT(RelErr(DipoleGradient_nT_m(ds, x), fd), 1e-6);

  // And superposition is the plain sum.
  Vec3 b = Vec3::Zero();
  Mat3 g = Mat3::Zero();
  for (const auto& d : ds) {
    b += DipoleField_nT(d, x);
    g += DipoleGradient_nT_m(d, x);
  }
  EXPECT_LT(RelErr(DipoleField_nT(ds, x), b), 1e-15);
  EXPECT_LT(RelErr(DipoleGradient_nT_m(ds, x), g), 1e-15);
  EXPECT_EQ(DipoleField_nT(std::vector<Dipole>{}, x), Vec3::Zero());
  EXPECT_EQ(DipoleGradient_nT_m(std::vector<Dipole>{}, x), Mat3::Zero());
}

TEST(Dipole, GradientIsSymmetricAndTraceless) {
  // Outside the sources curl B = 0 and div B = 0 (seed eq. 2).
  Rng rng(103);
  for (int trial = 0; trial < 500; ++trial) {
    const DipoleCase c = RandomCase(rng);
    const Mat3 g = DipoleGradient_nT_m(c.d, c.x);
    const double n = g.norm();
    ASSERT_GT(n, 0.0);
    EXPECT_LE((g - g.transpose()).norm(), 1e-12 * n) << "trial " << trial;
    EXPECT_LE(std::fabs(g.trace()), 1e-12 * n) << "trial " << trial;
  }
}

TEST(Dipole, FieldFallsAsInverseCubeAndGradientAsInverseFourthPower) {
  Rng rng(104);
  for (int trial = 0; trial < 200; ++trial) {
    const DipoleCase c = RandomCase(rng);
    const Vec3 u = RandomUnit(rng);
    const double s = rng.Uniform(2.0, 20.0);
    const Vec3 x1 = c.d.position_m + s * u, x2 = c.d.position_m + 2.0 * s * u;
    const Vec3 b1 = DipoleField_nT(c.d, x1), b2 = DipoleField_nT(c.d, x2);
    const Mat3 g1 = DipoleGradient_nT_m(c.d, x1), g2 = DipoleGradient_nT_m(c.d, x2);
    EXPECT_LT(RelErr(Vec3(8.0 * b2), b1), 1e-12) << "trial " << trial;
    EXPECT_LT(RelErr(Mat3(16.0 * g2), g1), 1e-12) << "trial " << trial;
  }
}

TEST(Dipole, AxialAndEquatorialFieldsMatchTextbookFormulas) {
  // Moment m along z, at p. On the axis, B = mu0/4pi * 2 m / r^3 along z; on the
  // equator, B = -mu0/4pi * m / r^3 (antiparallel). mu0/4pi = 1e-7 T m/A; 1 T = 1e9 nT.
  const double m = 1234.5, r = 7.25;
  const Dipole d{Vec3(1.0, -2.0, 3.0), Vec3(0.0, 0.0, m)};
  const double axial_nT = 2.0 * 1e-7 * m / (r * r * r) * 1e9;
  const double equatorial_nT = -1e-7 * m / (r * r * r) * 1e9;
  for (double sign : {1.0, -1.0}) {
    const Vec3 b = DipoleField_nT(d, d.position_m + Vec3(0, 0, sign * r));
    EXPECT_NEAR(b.z(), axial_nT, 1e-12 * axial_nT);
    EXPECT_NEAR(b.x(), 0.0, 1e-12 * axial_nT);
    EXPECT_NEAR(b.y(), 0.0, 1e-12 * axial_nT);
  }
  for (const Vec3& dir : {Vec3(1, 0, 0), Vec3(0, -1, 0), Vec3(std::sqrt(0.5), std::sqrt(0.5), 0)}) {
    const Vec3 b = DipoleField_nT(d, d.position_m + r * dir);
    EXPECT_NEAR(b.z(), equatorial_nT, 1e-12 * axial_nT);
    EXPECT_NEAR(b.head<2>().norm(), 0.0, 1e-12 * axial_nT);
  }
}

TEST(Dipole, AxialGradientMatchesTextbookFormula) {
  // On the axis of a z moment, at z = +r: dBz/dz = -6 mu0/4pi m / r^4 and
  // dBx/dx = dBy/dy = 3 mu0/4pi m / r^4, off-diagonals zero (differentiate
  // Bz = 2 mu0/4pi m / z^3 and use div B = 0 with axial symmetry). At z = -r the
  // tensor changes sign (it is odd in r).
  const double m = -800.0, r = 4.5;
  const Dipole d{Vec3::Zero(), Vec3(0.0, 0.0, m)};
  const double k = 1e-7 * m / std::pow(r, 4) * 1e9;
  const Mat3 g = DipoleGradient_nT_m(d, Vec3(0, 0, r));
  Mat3 expected = Mat3::Zero();
  expected.diagonal() << 3.0 * k, 3.0 * k, -6.0 * k;
  EXPECT_LT(RelErr(g, expected), 1e-13);
  const Mat3 g_below = DipoleGradient_nT_m(d, Vec3(0, 0, -r));
  EXPECT_LT(RelErr(g_below, Mat3(-expected)), 1e-13);
}

TEST(Dipole, FieldIsLinearInMomentAndTranslationInvariant) {
  Rng rng(105);
  const DipoleCase c = RandomCase(rng);
  Dipole scaled = c.d;
  scaled.moment_Am2 *= -3.0;
  EXPECT_LT(RelErr(DipoleField_nT(scaled, c.x), Vec3(-3.0 * DipoleField_nT(c.d, c.x))), 1e-15);
  const Vec3 shift(100.0, -50.0, 7.0);
  Dipole moved = c.d;
  moved.position_m += shift;
  EXPECT_LT(RelErr(DipoleField_nT(moved, c.x + shift), DipoleField_nT(c.d, c.x)), 1e-12);
  EXPECT_LT(RelErr(DipoleGradient_nT_m(moved, c.x + shift), DipoleGradient_nT_m(c.d, c.x)), 1e-12);
}

}  // namespace
}  // namespace gradcomp
