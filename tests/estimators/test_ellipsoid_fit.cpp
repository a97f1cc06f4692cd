// The single-sensor calibration from the field's magnitude (estimators/ellipsoid_fit.hpp):
// a known sensor model recovered from synthetic readings of a sphere, up to the
// rotation the magnitude cannot see; the vector matching that removes that rotation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "estimators/ellipsoid_fit.hpp"
#include "model/rng.hpp"
#include "model/sensor_errors.hpp"
#include "model/trajectory.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::kDeg;

// A fluxgate with large errors and a soft-iron-like distortion: M = (I + K) M_sensor.
Mat3 KnownM() {
  SensorErrors e;
  e.scale = Vec3(0.03, -0.02, 0.01);
  e.nonorthogonality_rad = Vec3(2 * kDeg, -1 * kDeg, 1.5 * kDeg);
  e.misalignment_rad = Vec3(3 * kDeg, -2 * kDeg, 5 * kDeg);
  Mat3 k;
  k << 0.05, 0.01, -0.02, 0.01, -0.03, 0.005, -0.02, 0.005, 0.02;
  return (Mat3::Identity() + k) * e.Matrix();
}
const Vec3 kOffset(300.0, -200.0, 150.0);

struct SphereReadings {
  std::vector<Vec3> b;
  std::vector<double> f;
  std::vector<Vec3> truth;  // B in the body frame
};

SphereReadings Sphere(std::size_t n, double sigma_nT, bool varying, std::uint64_t seed) {
  Rng rng(seed);
  const Mat3 m = KnownM();
  SphereReadings r;
  for (std::size_t s = 0; s < n; ++s) {
    const double f = varying ? 50000.0 + 300.0 * std::sin(0.01 * static_cast<double>(s)) : 50000.0;
    const Vec3 b = RandomRotation(rng) * Vec3(0, 0, f);
    Vec3 reading = m * b + kOffset;
    for (int k = 0; k < 3; ++k) reading[k] += sigma_nT * rng.Normal();
    r.b.push_back(reading);
    r.f.push_back(f);
    r.truth.push_back(b);
  }
  return r;
}

// Noise-free: W M is a rotation and the offset is exact, with a constant or a varying
// magnitude (a scalar magnetometer along the way).
TEST(EllipsoidFit, RecoversAKnownSensorModelUpToARotation) {
  for (bool varying : {false, true}) {
    const SphereReadings r = Sphere(200, 0.0, varying, 3);
    const EllipsoidFit fit = FitEllipsoid(r.b, r.f);
    const Mat3 rot = fit.w * KnownM();
    EXPECT_LT((rot.transpose() * rot - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-10) << varying;
    EXPECT_NEAR(rot.determinant(), 1.0, 1e-10);
    EXPECT_LT((fit.offset_nT - kOffset).norm(), 1e-5) << varying;
    EXPECT_LT(fit.rms_nT, 1e-6);
    // The rotation left is the one vector matching against the true field finds.
    std::vector<Vec3> recovered;
    for (const Vec3& b : r.b) recovered.push_back(fit.w * (b - fit.offset_nT));
    const Mat3 align = AlignVectors(recovered, r.truth);
    EXPECT_LT((align * rot - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-10);
  }
}

// With 1 nT of noise on 2000 readings the offset is found to a fraction of a nT and the
// shape to ~1e-5, and the rms of the magnitude residual is the noise along the field
// (1 nT: the noise's component along B).
TEST(EllipsoidFit, NoiseLeavesSmallErrors) {
  const SphereReadings r = Sphere(2000, 1.0, false, 5);
  const EllipsoidFit fit = FitEllipsoid(r.b, r.f);
  const Mat3 rot = fit.w * KnownM();
  EXPECT_LT((rot.transpose() * rot - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((fit.offset_nT - kOffset).norm(), 0.5);
  EXPECT_NEAR(fit.rms_nT, 1.0, 0.1);
}

// Turning about one axis only puts the readings on a circle: the ellipsoid is not
// determined, and the message says what is missing.
TEST(EllipsoidFit, OneAxisOfRotationIsNotEnough) {
  std::vector<Vec3> b;
  std::vector<double> f;
  const Mat3 m = KnownM();
  for (int s = 0; s < 100; ++s) {
    const double a = 0.0628 * s;
    b.push_back(m * Vec3(50000 * std::cos(a), 50000 * std::sin(a), 0.0) + kOffset);
    f.push_back(50000);
  }
  const std::string msg = test::InputErrorMessage([&] { FitEllipsoid(b, f, "sensor 2"); });
  EXPECT_TRUE(test::Contains(msg, "sensor 2")) << msg;
  EXPECT_TRUE(test::Contains(msg, "directions") || test::Contains(msg, "coverage")) << msg;
}

TEST(EllipsoidFit, AlignVectorsFindsAKnownRotation) {
  Rng rng(8);
  const Mat3 r = RandomRotation(rng);
  std::vector<Vec3> x, y;
  for (int s = 0; s < 10; ++s) {
    x.push_back(test::RandomVec(rng, 1000.0));
    y.push_back(r * x.back());
  }
  EXPECT_LT((AlignVectors(x, y) - r).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace gradcomp
