// Sensor errors (model/sensor_errors.hpp): the reading model, and what the seed's 36
// coefficients absorb of them: everything acting on the earth's and the vehicle's
// fields, exactly; the errors acting on the field differences, M_i dB_i instead of
// dB_i, not at all. Checked on the simulator's readings against the true fields.
#include <gtest/gtest.h>

#include <cmath>

#include "model/compensation.hpp"
#include "model/rng.hpp"
#include "model/sensor_errors.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::kDeg;

SensorErrorSet RandomErrors(Rng& rng) {
  SensorErrorSet e;
  for (SensorErrors& s : e) {
    s.scale = test::RandomVec(rng, 5e-3);
    s.nonorthogonality_rad = test::RandomVec(rng, 0.5 * kDeg);
    s.misalignment_rad = test::RandomVec(rng, 1.0 * kDeg);
    s.offset_nT = test::RandomVec(rng, 50.0);
  }
  return e;
}

// Each error on its own: scale factors scale the axes; a misalignment is a rotation of
// the reading (orthogonal, det 1, by the angle asked for); non-orthogonal axes are unit
// vectors at the angles asked for.
TEST(SensorErrors, ReadingModelOfEachError) {
  SensorErrors s;
  s.scale = Vec3(0.01, -0.02, 0.005);
  EXPECT_TRUE(s.Matrix().isApprox(Vec3(1.01, 0.98, 1.005).asDiagonal().toDenseMatrix(), 1e-15));
  s = {};
  s.misalignment_rad = Vec3(0, 0, 2 * kDeg);
  const Mat3 r = s.Matrix();
  EXPECT_NEAR((r * r.transpose() - Mat3::Identity()).norm(), 0, 1e-15);
  EXPECT_NEAR(r.determinant(), 1, 1e-15);
  // The sensor frame turned by +2 deg about z reads a field along body x at -2 deg.
  const Vec3 b = s.Read(Vec3(1000, 0, 0));
  EXPECT_NEAR(std::atan2(b.y(), b.x()), -2 * kDeg, 1e-12);
  s = {};
  s.nonorthogonality_rad = Vec3(1 * kDeg, 0.5 * kDeg, -0.3 * kDeg);
  const Mat3 n = s.Matrix();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(n.row(k).norm(), 1, 1e-15);
  EXPECT_NEAR(std::asin(n.row(0).dot(n.row(1))), 1 * kDeg, 1e-12);  // the x-y axis angle is 90 - a_xy
  s = {};
  s.offset_nT = Vec3(3, -4, 5);
  EXPECT_EQ(s.Read(Vec3(10, 20, 30)), Vec3(13, 16, 35));
}

// With the effective coefficients k_i1 = A_i A_1^-1 - I, b_i1 = c_i - (I + k_i1) c_1, the
// compensated differences are M_i (B_i - B_1) of the true fields, sample by sample: zero
// in a uniform field, the sensors' distortion of the target's differences with one.
TEST(SensorErrors, CoefficientsAbsorbAllButTheDifferences) {
  Rng rng(42);
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.vehicle.sensor_errors = RandomErrors(rng);
  sc.trajectory.spread_m = 3.0;
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  for (bool target : {false, true}) {
    sc.targets.clear();
    if (target) sc.targets.push_back({Vec3(2, -3, 12), Vec3(2e4, 1e4, 5e4)});
    const std::vector<SimulatedSample> s = Simulate(sc, 40, 7);
    double max_rel = 0, max_diff = 0;
    for (const SimulatedSample& smp : s) {
      const std::array<Vec3, 4> bt = TrueSensorFields(sc, smp.pose);
      const std::array<Vec3, 4> c = CompensateReadings(smp.b_nT, truth);
      for (int i = 1; i < 4; ++i) {
        const Vec3 expected = (*sc.vehicle.sensor_errors)[static_cast<std::size_t>(i)].Matrix() * (bt[i] - bt[0]);
        const Vec3 got = c[i] - smp.b_nT[0];
        max_rel = std::max(max_rel, (got - expected).norm() / smp.b_nT[0].norm());
        max_diff = std::max(max_diff, (bt[i] - bt[0]).norm());
      }
    }
    EXPECT_LT(max_rel, 1e-13) << (target ? "with" : "without") << " a target";
    if (target) {
      EXPECT_GT(max_diff, 10.0) << "the target must make the differences visible";
    }
  }
  // Without sensor errors the formula is the seed's: (K_i - K_1)(I + K_1)^-1.
  Vehicle v = Lv2013Vehicle();
  const Coefficients seed = TrueCoefficients(v);
  v.sensor_errors = SensorErrorSet{};
  const Coefficients zero_errors = TrueCoefficients(v);
  EXPECT_LT((seed.k - zero_errors.k).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((seed.b_nT - zero_errors.b_nT).cwiseAbs().maxCoeff(), 1e-11);
}

TEST(SensorErrors, ValidateNamesTheQuantity) {
  SensorErrors s;
  s.misalignment_rad = Vec3(0, 0, 40 * kDeg);
  const std::string msg = test::InputErrorMessage([&] { s.Validate("sensors: sensor 2"); });
  EXPECT_TRUE(test::Contains(msg, "sensor 2")) << msg;
  EXPECT_TRUE(test::Contains(msg, "misalignment")) << msg;
}

}  // namespace
}  // namespace gradcomp
