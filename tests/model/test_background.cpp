// Earth field components and attitude rotations.
#include <gtest/gtest.h>

#include <cmath>

#include "model/background.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::RelErr;

void ExpectVecNear(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": got " << a.transpose() << ", expected " << b.transpose();
}

TEST(EarthField, NedComponentsForKnownAngles) {
  const double f = 48000.0, tol = 1e-10 * f;
  ExpectVecNear(EarthField::Constant(f, 90.0, 0.0).Ned_nT(), Vec3(0, 0, f), tol, "inc 90 (north magnetic pole)");
  ExpectVecNear(EarthField::Constant(f, 90.0, 37.0).Ned_nT(), Vec3(0, 0, f), tol, "inc 90, any declination");
  ExpectVecNear(EarthField::Constant(f, -90.0, 0.0).Ned_nT(), Vec3(0, 0, -f), tol, "inc -90 (points up)");
  ExpectVecNear(EarthField::Constant(f, 0.0, 0.0).Ned_nT(), Vec3(f, 0, 0), tol, "inc 0 dec 0");
  ExpectVecNear(EarthField::Constant(f, 0.0, 90.0).Ned_nT(), Vec3(0, f, 0), tol, "inc 0 dec 90 (east)");
  ExpectVecNear(EarthField::Constant(f, 0.0, -90.0).Ned_nT(), Vec3(0, -f, 0), tol, "inc 0 dec -90 (west)");
  ExpectVecNear(EarthField::Constant(f, 60.0, 0.0).Ned_nT(), Vec3(0.5 * f, 0, std::sqrt(3.0) / 2 * f), tol, "inc 60");
  // Horizontal intensity F cos(inc), split by declination: north F cos(inc) cos(dec).
  ExpectVecNear(EarthField::Constant(f, 30.0, 45.0).Ned_nT(),
                Vec3(std::sqrt(3.0) / 2 * f * std::sqrt(0.5), std::sqrt(3.0) / 2 * f * std::sqrt(0.5), 0.5 * f),
                tol, "inc 30 dec 45");
}

TEST(EarthField, IntensityIsPreserved) {
  Rng rng(401);
  for (int trial = 0; trial < 100; ++trial) {
    const double intensity = rng.Uniform(2e4, 7e4), inclination = rng.Uniform(-90, 90);  // drawn in this order
    const EarthField e = EarthField::Constant(intensity, inclination, rng.Uniform(-180, 180));
    const Vec3 b = e.Ned_nT();
    EXPECT_NEAR(b.norm(), e.intensity_nT, 1e-10 * e.intensity_nT);
    // Inclination: angle below the horizontal.
    EXPECT_NEAR(std::atan2(b.z(), b.head<2>().norm()) / kDegToRad, e.inclination_deg, 1e-9);
  }
}

TEST(Attitude, BodyToNedIsARotation) {
  Rng rng(402);
  for (int trial = 0; trial < 200; ++trial) {
    const Attitude a{rng.Uniform(-180, 180), rng.Uniform(-90, 90), rng.Uniform(-180, 180)};
    const Mat3 r = BodyToNed(a);
    EXPECT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-14) << "trial " << trial;
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14) << "trial " << trial;
  }
}

TEST(Attitude, ElementaryRotationsFollowAerospaceConvention) {
  const double tol = 1e-15;
  const Vec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  // Yaw 90: nose (body x) points east.
  ExpectVecNear(BodyToNed({0, 0, 90}) * x, Vec3(0, 1, 0), tol, "yaw 90, body x");
  ExpectVecNear(BodyToNed({0, 0, 90}) * y, Vec3(-1, 0, 0), tol, "yaw 90, body y");
  ExpectVecNear(BodyToNed({0, 0, 90}) * z, z, tol, "yaw 90, body z");
  // Pitch 90: nose up (NED -z).
  ExpectVecNear(BodyToNed({0, 90, 0}) * x, Vec3(0, 0, -1), tol, "pitch 90, body x");
  // Roll 90: right wing (body y) down.
  ExpectVecNear(BodyToNed({90, 0, 0}) * y, Vec3(0, 0, 1), tol, "roll 90, body y");
  // Zero attitude is the identity.
  EXPECT_EQ(BodyToNed({0, 0, 0}), Mat3::Identity());
  // Order z-y-x: R = Rz(yaw) Ry(pitch) Rx(roll).
  const Mat3 composite = BodyToNed({30, 20, 10});
  const Mat3 product = BodyToNed({0, 0, 10}) * BodyToNed({0, 20, 0}) * BodyToNed({30, 0, 0});
  EXPECT_LT((composite - product).norm(), 1e-15);
}

double WrapBackgroundDeg(double d) {
  d = std::fmod(d, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

TEST(Attitude, AttitudeFromRotationInvertsBodyToNed) {
  Rng rng(403);
  for (int trial = 0; trial < 1000; ++trial) {
    // Away from gimbal lock (pitch +-90), where roll and yaw are not separately defined.
    const Attitude a{rng.Uniform(-179.9, 179.9), rng.Uniform(-89.0, 89.0), rng.Uniform(-179.9, 179.9)};
    const Attitude back = AttitudeFromRotation(BodyToNed(a));
    EXPECT_NEAR(WrapBackgroundDeg(back.roll_deg - a.roll_deg), 0.0, 1e-9) << "trial " << trial;
    EXPECT_NEAR(back.pitch_deg, a.pitch_deg, 1e-9) << "trial " << trial;
    EXPECT_NEAR(WrapBackgroundDeg(back.yaw_deg - a.yaw_deg), 0.0, 1e-9) << "trial " << trial;
    EXPECT_GE(back.pitch_deg, -90.0);
    EXPECT_LE(back.pitch_deg, 90.0);
  }
}

TEST(Attitude, AttitudeFromRotationReproducesAnyRotation) {
  // Angles out of range (pitch beyond 90) describe a rotation that has an in-range
  // attitude: the round trip of the matrix must hold.
  Rng rng(404);
  for (int trial = 0; trial < 200; ++trial) {
    const Mat3 r = BodyToNed({rng.Uniform(-400, 400), rng.Uniform(-200, 200), rng.Uniform(-400, 400)});
    const Attitude a = AttitudeFromRotation(r);
    EXPECT_LT(RelErr(BodyToNed(a), r), 1e-7) << "trial " << trial;
    EXPECT_GT(a.roll_deg, -180.0 - 1e-9);
    EXPECT_LE(a.roll_deg, 180.0);
    EXPECT_GE(a.pitch_deg, -90.0);
    EXPECT_LE(a.pitch_deg, 90.0);
  }
}

}  // namespace
}  // namespace gradcomp
