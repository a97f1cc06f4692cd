// The difference algorithm (seed eq. 3-5) and the array geometry.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <limits>

#include "model/dipole.hpp"
#include "model/gradiometer.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RandomVec;
using test::RelErr;

// A non-orthogonal tetrahedron with sensor 1 away from the origin.
std::array<Vec3, 4> SkewedPositions() {
  return {Vec3(0.30, -0.20, 0.10), Vec3(1.10, 0.15, -0.05), Vec3(0.55, 0.90, 0.20),
          Vec3(0.10, 0.35, 0.85)};
}

std::array<Vec3, 4> Readings(const std::array<Vec3, 4>& p, const Vec3& b0, const Mat3& g) {
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) b[i] = b0 + g * p[i];
  return b;
}

TEST(Gradiometer, TrirectangularGeometry) {
  const Gradiometer g = Gradiometer::Trirectangular(0.5);
  const auto& p = g.positions_m();
  EXPECT_EQ(p[0], Vec3::Zero());
  EXPECT_EQ(p[1], Vec3(0.5, 0, 0));
  EXPECT_EQ(p[2], Vec3(0, 0.5, 0));
  EXPECT_EQ(p[3], Vec3(0, 0, 0.5));
  EXPECT_LT(RelErr(g.DifferenceMatrix(), Mat3(0.5 * Mat3::Identity())), 1e-15);
  EXPECT_LT(RelErr(g.a(), Mat3(2.0 * Mat3::Identity())), 1e-15);
  EXPECT_NEAR(g.Condition(), 1.0, 1e-12);
  EXPECT_LT(RelErr(g.Centroid_m(), Vec3(0.125, 0.125, 0.125)), 1e-15);
}

TEST(Gradiometer, DifferenceMatrixRowsAndInverseTranspose) {
  const auto p = SkewedPositions();
  const Gradiometer g = Gradiometer::FromPositions(p);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(Vec3(g.DifferenceMatrix().row(i).transpose()), Vec3(p[i + 1] - p[0])) << "row " << i;
  // a = (A^T)^-1, i.e. A^T a = I.
  EXPECT_LT((g.DifferenceMatrix().transpose() * g.a() - Mat3::Identity()).norm(), 1e-13);
  const Vec3 centroid = (p[0] + p[1] + p[2] + p[3]) / 4.0;
  EXPECT_LT(RelErr(g.Centroid_m(), centroid), 1e-15);
  EXPECT_GT(g.Condition(), 1.0);
  EXPECT_LT(g.Condition(), 10.0);
}

TEST(Gradiometer, ExactForLinearFieldOnTrirectangularLayout) {
  Rng rng(201);
  const Gradiometer grad = Gradiometer::Trirectangular(0.5);
  for (int trial = 0; trial < 100; ++trial) {
    // Any matrix, not only a potential field's: the algorithm solves a linear system.
    Mat3 g;
    for (int i = 0; i < 9; ++i) g(i / 3, i % 3) = rng.Uniform(-300.0, 300.0);
    const Vec3 b0 = RandomVec(rng, 5e4);
    const Mat3 est = grad.DifferenceTensor(Readings(grad.positions_m(), b0, g));
    EXPECT_LT(RelErr(est, g), 1e-12) << "trial " << trial;
  }
}

TEST(Gradiometer, ExactForLinearFieldOnSkewedLayout) {
  Rng rng(202);
  const Gradiometer grad = Gradiometer::FromPositions(SkewedPositions());
  for (int trial = 0; trial < 100; ++trial) {
    Mat3 g;
    for (int i = 0; i < 9; ++i) g(i / 3, i % 3) = rng.Uniform(-300.0, 300.0);
    const Vec3 b0 = RandomVec(rng, 5e4);
    const Mat3 est = grad.DifferenceTensor(Readings(grad.positions_m(), b0, g));
    EXPECT_LT(RelErr(est, g), 1e-12) << "trial " << trial;
  }
}

TEST(Gradiometer, ExactForLinearFieldOnRandomLayouts) {
  Rng rng(203);
  int tested = 0;
  while (tested < 100) {
    std::array<Vec3, 4> p;
    for (auto& x : p) x = RandomVec(rng, 2.0);
    if (ConditionNumber((Mat3() << (p[1] - p[0]).transpose(), (p[2] - p[0]).transpose(),
                         (p[3] - p[0]).transpose())
                            .finished()) > 50.0)
      continue;
    const Gradiometer grad = Gradiometer::FromPositions(p);
    Mat3 g;
    for (int i = 0; i < 9; ++i) g(i / 3, i % 3) = rng.Uniform(-300.0, 300.0);
    const Vec3 b0 = RandomVec(rng, 5e4);
    EXPECT_LT(RelErr(grad.DifferenceTensor(Readings(p, b0, g)), g), 1e-11) << "layout " << tested;
    ++tested;
  }
}

// Sensors at c + d (q_i - mean q): the shape q scaled to baseline d, centroid fixed at c.
std::array<Vec3, 4> Scaled(const std::array<Vec3, 4>& q, const Vec3& c, double d) {
  const Vec3 mean = (q[0] + q[1] + q[2] + q[3]) / 4.0;
  std::array<Vec3, 4> p;
  for (int i = 0; i < 4; ++i) p[i] = c + d * (q[i] - mean);
  return p;
}

// Error of the difference algorithm against the analytic tensor at the centroid for a
// dipole field, as the baseline halves. With x_i = p_i - c and the Taylor expansion
// B(p_i) = B(c) + G x_i + 1/2 H[x_i, x_i] + O(d^3), the column i-1 of the difference
// matrix is G (p_i - p_1) + 1/2 H[p_i - p_1, x_i + x_1] + O(d^3). The second term is
// O(d^2) and does not vanish in general (x_i + x_1 differs from column to column), and
// a = (A^T)^-1 is O(1/d): the error at the centroid is first order in d, so the ratio
// tends to 1/2 when d halves (about 0.49 already from 1 m to 0.5 m here). We assert
// 0.45 <= ratio <= 0.55: first order as derived (<= 0.55 is the requirement; the lower
// bound pins the derivation), and a small error for the smallest baseline.
void CheckConvergence(const std::array<Vec3, 4>& shape, const char* name) {
  const Dipole dip{Vec3(3.0, -4.0, 12.0), Vec3(2000.0, 1000.0, 3000.0)};
  const Vec3 c(0.2, 0.1, -0.3);
  const Mat3 truth = DipoleGradient_nT_m(dip, c);
  double prev = 0.0;
  for (int k = 0; k < 6; ++k) {
    const double d = 1.0 / std::pow(2.0, k);  // 1 m down to 1/32 m
    const auto p = Scaled(shape, c, d);
    const Gradiometer grad = Gradiometer::FromPositions(p);
    std::array<Vec3, 4> b;
    for (int i = 0; i < 4; ++i) b[i] = DipoleField_nT(dip, p[i]);
    const double err = (grad.DifferenceTensor(b) - truth).norm();
    if (k > 0) {
      EXPECT_LE(err / prev, 0.55) << name << ": baseline " << d;
      EXPECT_GE(err / prev, 0.45) << name << ": baseline " << d;
    }
    prev = err;
  }
  // At 1/32 m from a 13 m dipole, first order: error ~ d * |H| ~ d * 5 |G| / r.
  EXPECT_LT(prev, 2e-2 * truth.norm()) << name;
}

TEST(Gradiometer, ConvergesToCentroidTensorOfDipoleTrirectangular) {
  CheckConvergence({Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, "trirectangular");
}

TEST(Gradiometer, ConvergesToCentroidTensorOfDipoleSkewed) {
  CheckConvergence(SkewedPositions(), "skewed");
}

TEST(Gradiometer, CoplanarPositionsThrowWithConditionNumber) {
  const std::array<Vec3, 4> planar = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)};
  const std::string msg = InputErrorMessage([&] { Gradiometer::FromPositions(planar); });
  EXPECT_TRUE(Contains(msg, "condition number")) << msg;
  EXPECT_TRUE(Contains(msg, "coplanar")) << msg;

  // A tilted plane, sensor 1 off the origin.
  const Vec3 n = Vec3(1, 2, 3).normalized(), u = n.unitOrthogonal(), v = n.cross(u);
  const Vec3 o(5, -1, 2);
  const std::array<Vec3, 4> tilted = {o, o + u, o + v, o + 0.3 * u - 0.7 * v};
  EXPECT_TRUE(Contains(InputErrorMessage([&] { Gradiometer::FromPositions(tilted); }),
                       "condition number"));
}

TEST(Gradiometer, NearlyCoplanarPositionsThrow) {
  const std::array<Vec3, 4> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, 0.3, 1e-9)};
  const std::string msg = InputErrorMessage([&] { Gradiometer::FromPositions(p); });
  EXPECT_TRUE(Contains(msg, "condition number")) << msg;
}

TEST(Gradiometer, DegeneratePositionsThrow) {
  const Vec3 z = Vec3::Zero();
  // Collinear, coincident, all at one point.
  EXPECT_THROW(Gradiometer::FromPositions({z, Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(3, 0, 0)}), InputError);
  EXPECT_THROW(Gradiometer::FromPositions({z, z, Vec3(0, 1, 0), Vec3(0, 0, 1)}), InputError);
  EXPECT_THROW(Gradiometer::FromPositions({z, z, z, z}), InputError);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Gradiometer::FromPositions({z, Vec3(nan, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}), InputError);
  EXPECT_THROW(Gradiometer::FromPositions({z, Vec3(1, 0, 0), Vec3(0, inf, 0), Vec3(0, 0, 1)}), InputError);
  EXPECT_THROW(Gradiometer::Trirectangular(0.0), InputError);
  EXPECT_THROW(Gradiometer::Trirectangular(-1.0), InputError);
  EXPECT_THROW(Gradiometer::Trirectangular(nan), InputError);
  EXPECT_THROW(Gradiometer::Trirectangular(inf), InputError);
}

TEST(Gradiometer, ConditionNumberLimitIsConfigurable) {
  const std::array<Vec3, 4> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 0.01)};
  const Gradiometer g = Gradiometer::FromPositions(p);  // condition 100: accepted by default
  EXPECT_NEAR(g.Condition(), 100.0, 1e-9);
  EXPECT_THROW(Gradiometer::FromPositions(p, 50.0), InputError);
}

TEST(Gradiometer, ConditionNumberAndSpectralNorm) {
  Mat3 d = Mat3::Zero();
  d.diagonal() << 3.0, -5.0, 1.0;
  EXPECT_NEAR(SpectralNorm(d), 5.0, 1e-13);
  EXPECT_NEAR(ConditionNumber(d), 5.0, 1e-13);
  EXPECT_EQ(ConditionNumber(Mat3(Mat3::Zero())), std::numeric_limits<double>::infinity());
  EXPECT_EQ(SpectralNorm(Mat3::Zero()), 0.0);

  // Invariant under rotations on either side; equal to the largest singular value of a
  // non-symmetric matrix.
  Rng rng(204);
  for (int trial = 0; trial < 50; ++trial) {
    const Mat3 q1 = Eigen::Quaterniond(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal())
                        .normalized()
                        .toRotationMatrix();
    const Mat3 q2 = Eigen::Quaterniond(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal())
                        .normalized()
                        .toRotationMatrix();
    const double s1 = rng.Uniform(10, 20), s2 = rng.Uniform(1, 10), s3 = rng.Uniform(0.1, 1);
    Mat3 s = Mat3::Zero();
    s.diagonal() << s2, -s1, s3;
    const Mat3 m = q1 * s * q2;
    EXPECT_NEAR(SpectralNorm(m), s1, 1e-12 * s1);
    EXPECT_NEAR(ConditionNumber(m), s1 / s3, 1e-10 * s1 / s3);
  }
}

}  // namespace
}  // namespace gradcomp
