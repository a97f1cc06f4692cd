// Vehicle interference (seed eq. 6-18) and the simulator: the compensation model must
// be exact for noise-free data generated with the reference-sensor driver (eq. 13).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "model/compensation.hpp"
#include "model/dipole.hpp"
#include "model/gradiometer.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"
#include "model/vehicle.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RandomUnit;
using test::RandomVec;
using test::RelErr;

Mat3 RandomSymmetric(Rng& rng, double half) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c) m(r, c) = m(c, r) = rng.Uniform(-half, half);
  return m;
}

Vehicle RandomVehicle(Rng& rng) {
  Vehicle v;
  for (int i = 0; i < 4; ++i) {
    v.K[i] = RandomSymmetric(rng, 1e-2);
    v.Bh_nT[i] = RandomVec(rng, 1e3);
  }
  return v;
}

// A random, well-conditioned array with sensor 1 anywhere.
std::array<Vec3, 4> RandomArray(Rng& rng) {
  while (true) {
    std::array<Vec3, 4> p;
    p[0] = RandomVec(rng, 1.0);
    for (int i = 1; i < 4; ++i) p[i] = p[0] + RandomVec(rng, 1.0);
    Mat3 a;
    for (int i = 0; i < 3; ++i) a.row(i) = (p[i + 1] - p[0]).transpose();
    if (ConditionNumber(a) < 20.0) return p;
  }
}

Scenario Lv2013Scenario() {
  Scenario sc;
  sc.positions_m = {Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField::Constant(50000.0, 60.0, -5.0);
  sc.targets = {Dipole{Vec3(0, 0, 15), Vec3(2000, 1000, 3000)}};
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  sc.trajectory.spread_m = 4.0;
  return sc;
}

Scenario RandomScenario(Rng& rng) {
  Scenario sc;
  sc.positions_m = RandomArray(rng);
  sc.vehicle = RandomVehicle(rng);
  const double intensity = rng.Uniform(2e4, 6.5e4), inclination = rng.Uniform(-90, 90);  // drawn in this order
  sc.background = EarthField::Constant(intensity, inclination, rng.Uniform(-30, 30));
  const int ntargets = static_cast<int>(rng.Below(3));  // 0, 1 or 2
  for (int t = 0; t < ntargets; ++t)
    sc.targets.push_back(Dipole{rng.Uniform(6.0, 20.0) * RandomUnit(rng), RandomVec(rng, 5e3)});
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  sc.trajectory.spread_m = rng.Uniform(0.0, 2.0);
  return sc;
}

// The true body-frame fields at the sensors, computed here from the pose.
std::array<Vec3, 4> TrueFields(const Scenario& sc, const Pose& pose) {
  const Mat3& r = pose.body_to_ned;
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) {
    Vec3 world = sc.background.Ned_nT();
    for (const auto& d : sc.targets) world += DipoleField_nT(d, pose.position_m + r * sc.positions_m[i]);
    b[i] = r.transpose() * world;
  }
  return b;
}

// Checks, for every noise-free sample: the readings follow seed eq. 8 with the
// eq. 13 driver, gref is the difference tensor of the true fields, and
// G_m - G_ref = D(k, b) (seed eq. 17) with the true coefficients of eq. 14.
void CheckInterferenceIdentity(const Scenario& sc, std::size_t n, std::uint64_t seed,
                               const std::string& what) {
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  const auto samples = Simulate(sc, n, seed);
  ASSERT_EQ(samples.size(), n);
  for (std::size_t s = 0; s < n; ++s) {
    const SimulatedSample& smp = samples[s];
    const auto b_true = TrueFields(sc, smp.pose);
    for (int i = 0; i < 4; ++i) {
      const Vec3 expected = b_true[i] + sc.vehicle.K[i] * b_true[0] + sc.vehicle.Bh_nT[i];
      EXPECT_LT(RelErr(smp.b_nT[i], expected), 1e-12) << what << " sample " << s << " sensor " << i + 1;
    }
    const Mat3 gref = grad.DifferenceTensor(b_true);
    EXPECT_LT((smp.gref - gref).norm(), 1e-9 * std::max(1.0, gref.norm())) << what << " sample " << s;

    const Mat3 gm = grad.DifferenceTensor(smp.b_nT);
    const Mat3 d = InterferenceTensor(truth, smp.b_nT[0], grad.a());
    ASSERT_GT(d.norm(), 0.0);
    EXPECT_LT(RelErr(Mat3(gm - smp.gref), d), 1e-9) << what << " sample " << s;
    // Seed eq. 18 recovers the interference-free tensor.
    EXPECT_LT((Compensate(gm, truth, smp.b_nT[0], grad.a()) - smp.gref).norm(), 1e-9 * d.norm())
        << what << " sample " << s;
  }
}

TEST(Interference, IdentityHoldsForLv2013Vehicle) {
  CheckInterferenceIdentity(Lv2013Scenario(), 150, 2013, "lv2013");
}

TEST(Interference, IdentityHoldsForRandomVehicles) {
  Rng rng(301);
  for (int v = 0; v < 25; ++v) {
    Scenario sc = RandomScenario(rng);
    CheckInterferenceIdentity(sc, 20, 1000 + static_cast<std::uint64_t>(v), "vehicle " + std::to_string(v));
  }
}

TEST(Interference, IdentityHoldsOnManeuverAndSurveyTrajectories) {
  Scenario sc = Lv2013Scenario();
  sc.trajectory.kind = TrajectoryKind::kManeuver;
  sc.trajectory.speed_mps = 1.0;
  CheckInterferenceIdentity(sc, 200, 7, "maneuver");
  sc.trajectory.kind = TrajectoryKind::kSurvey;
  sc.trajectory.depth_m = 5.0;
  CheckInterferenceIdentity(sc, 200, 7, "survey");
}

TEST(Interference, EarthOnlyDriverBreaksTheModelNearATarget) {
  // With B^b = earth field only, the induced field ignores the target's field, while
  // eq. 13 assumes B^b = B_1: the residual G_m - G_ref - D = -k B_target,1 a is real.
  Scenario sc = Lv2013Scenario();
  sc.induced_driver = InducedDriver::kEarthOnly;
  sc.targets = {Dipole{Vec3(0, 0, 5), Vec3(2000, 1000, 3000)}};  // ~3000 nT at the array
  sc.trajectory.spread_m = 0.5;
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  const auto samples = Simulate(sc, 50, 11);
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const auto& smp = samples[s];
    const Mat3 gm = grad.DifferenceTensor(smp.b_nT);
    const Mat3 d = InterferenceTensor(truth, smp.b_nT[0], grad.a());
    const double mismatch = RelErr(Mat3(gm - smp.gref), d);
    EXPECT_GT(mismatch, 1e-4) << "sample " << s;

    // The readings follow eq. 8 with the earth field (body frame) as driver.
    const auto b_true = TrueFields(sc, smp.pose);
    const Vec3 earth_body = smp.pose.body_to_ned.transpose() * sc.background.Ned_nT();
    for (int i = 0; i < 4; ++i)
      EXPECT_LT(RelErr(smp.b_nT[i], Vec3(b_true[i] + sc.vehicle.K[i] * earth_body + sc.vehicle.Bh_nT[i])),
                1e-12);
    // The residual is exactly the unmodelled term. With B_i = E + T_i (earth + target),
    // B_i' = B_i + K_i E + B_i^h, so B_1' = (I + K_1) E + T_1 + B_1^h and
    // k_i1 B_1' + b_i1 = (K_i - K_1) E + B_i1^h + k_i1 T_1, while the readings carry
    // (K_i - K_1) E + B_i1^h: G_m - G_ref - D = -[k_21 T_1, k_31 T_1, k_41 T_1] a.
    Mat3 m;
    const Vec3 target1 = b_true[0] - earth_body;
    for (int j = 0; j < 3; ++j) m.col(j) = -truth.k.block<3, 3>(0, 3 * j) * target1;
    EXPECT_LT((gm - smp.gref - d - m * grad.a()).norm(), 1e-9 * d.norm()) << "sample " << s;
  }
}

TEST(Interference, EarthOnlyDriverWithoutTargetsIsExact) {
  // No target: the total field is the earth field, the two drivers coincide.
  Scenario sc = Lv2013Scenario();
  sc.induced_driver = InducedDriver::kEarthOnly;
  sc.targets.clear();
  CheckInterferenceIdentity(sc, 50, 12, "earth only, no target");
}

TEST(Interference, TrueCoefficientsMatchHandDerivationOfEq14) {
  // K_1 diagonal: (I + K_1)^-1 = diag(1 / (1 + a_c)), so (K_i - K_1)(I + K_1)^-1 has
  // entries E_rc / (1 + a_c), and b_i1 = (B_i^h - B_1^h) - k_i1 B_1^h.
  const double a[3] = {0.5, 0.1, 0.2};
  double e2[3][3] = {{1e-3, 2e-4, -1e-4}, {2e-4, 0.0, 5e-5}, {-1e-4, 5e-5, 2e-3}};  // K_2 - K_1
  const double e4 = 3e-3;                                                        // K_4 = K_1 + e4 I
  const double bh1[3] = {4000, 2500, 1800};
  const double bh2[3] = {4005, 2497, 1803};
  const double bh3[3] = {4003, 2492, 1800};
  const double bh4[3] = {4000, 2502, 1806};

  Vehicle v;
  v.K[0] = Mat3::Zero();
  for (int c = 0; c < 3; ++c) v.K[0](c, c) = a[c];
  v.K[1] = v.K[0];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v.K[1](r, c) += e2[r][c];
  v.K[2] = v.K[0];  // K_3 = K_1: k_31 = 0, b_31 = B_3^h - B_1^h
  v.K[3] = v.K[0] + e4 * Mat3::Identity();
  v.Bh_nT = {Vec3(bh1[0], bh1[1], bh1[2]), Vec3(bh2[0], bh2[1], bh2[2]), Vec3(bh3[0], bh3[1], bh3[2]),
             Vec3(bh4[0], bh4[1], bh4[2])};
  const Coefficients c = TrueCoefficients(v);

  double k21[3][3], k41[3][3];
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) {
      k21[r][col] = e2[r][col] / (1.0 + a[col]);
      k41[r][col] = r == col ? e4 / (1.0 + a[col]) : 0.0;
    }
  for (int r = 0; r < 3; ++r) {
    double b21 = bh2[r] - bh1[r], b41 = bh4[r] - bh1[r];
    for (int col = 0; col < 3; ++col) {
      b21 -= k21[r][col] * bh1[col];
      b41 -= k41[r][col] * bh1[col];
    }
    for (int col = 0; col < 3; ++col) {
      EXPECT_NEAR(c.k(r, col), k21[r][col], 1e-15) << r << "," << col;
      EXPECT_EQ(c.k(r, 3 + col), 0.0) << r << "," << col;
      EXPECT_NEAR(c.k(r, 6 + col), k41[r][col], 1e-15) << r << "," << col;
    }
    EXPECT_NEAR(c.b_nT(r, 0), b21, 1e-11) << r;
    EXPECT_NEAR(c.b_nT(r, 1), bh3[r] - bh1[r], 1e-11) << r;
    EXPECT_NEAR(c.b_nT(r, 2), b41, 1e-11) << r;
  }
}

TEST(Interference, TrueCoefficientsOfIdenticalSensorsAreZero) {
  Rng rng(302);
  Vehicle v;
  const Mat3 k = RandomSymmetric(rng, 0.3);
  const Vec3 bh = RandomVec(rng, 1e3);
  for (int i = 0; i < 4; ++i) {
    v.K[i] = k;
    v.Bh_nT[i] = bh;
  }
  const Coefficients c = TrueCoefficients(v);
  EXPECT_EQ(c.k, KMatrix::Zero());
  EXPECT_EQ(c.b_nT, Mat3::Zero());
}

TEST(Interference, InterferenceTensorFollowsEq17) {
  // D = [k21 B1' + b21, k31 B1' + b31, k41 B1' + b41] a, built entry by entry.
  Rng rng(303);
  Coefficients c;
  for (int r = 0; r < 3; ++r) {
    for (int j = 0; j < 9; ++j) c.k(r, j) = rng.Uniform(0, 0.01);
    for (int j = 0; j < 3; ++j) c.b_nT(r, j) = rng.Uniform(0, 10);
  }
  const Vec3 b1 = RandomVec(rng, 6e4);
  const Gradiometer grad = Gradiometer::FromPositions(RandomArray(rng));
  Mat3 m = Mat3::Zero();
  for (int j = 0; j < 3; ++j)      // column: sensor j + 2
    for (int r = 0; r < 3; ++r) {  // component
      double s = c.b_nT(r, j);
      for (int q = 0; q < 3; ++q) s += c.k(r, 3 * j + q) * b1[q];
      m(r, j) = s;
    }
  const Mat3 expected = m * grad.a();
  EXPECT_LT(RelErr(InterferenceTensor(c, b1, grad.a()), expected), 1e-14);
  const Mat3 gm = RandomSymmetric(rng, 100);
  EXPECT_LT(RelErr(Compensate(gm, c, b1, grad.a()), Mat3(gm - expected)), 1e-14);
}

TEST(Coefficients, ThetaOrderIsKRowMajorThenBRowMajor) {
  Coefficients c;
  for (int r = 0; r < 3; ++r) {
    for (int j = 0; j < 9; ++j) c.k(r, j) = 100.0 * r + j;
    for (int j = 0; j < 3; ++j) c.b_nT(r, j) = 1000.0 + 10.0 * r + j;
  }
  const Theta t = c.ToTheta();
  for (int r = 0; r < 3; ++r) {
    for (int j = 0; j < 9; ++j) EXPECT_EQ(t[9 * r + j], 100.0 * r + j) << "k " << r << "," << j;
    for (int j = 0; j < 3; ++j) EXPECT_EQ(t[27 + 3 * r + j], 1000.0 + 10.0 * r + j) << "b " << r << "," << j;
  }
}

TEST(Coefficients, ThetaRoundTrip) {
  Rng rng(304);
  for (int trial = 0; trial < 20; ++trial) {
    Theta t;
    for (int i = 0; i < kNumTheta; ++i) t[i] = rng.Normal();
    EXPECT_EQ(Coefficients::FromTheta(t).ToTheta(), t);
    const Coefficients c = TrueCoefficients(RandomVehicle(rng));
    const Coefficients back = Coefficients::FromTheta(c.ToTheta());
    EXPECT_EQ(back.k, c.k);
    EXPECT_EQ(back.b_nT, c.b_nT);
  }
}

TEST(Vehicle, Lv2013PresetIsSeedEq22) {
  const Vehicle v = Lv2013Vehicle();
  Mat3 k1;
  k1 << 0.5, 0.02, 0.03, 0.02, 0.1, 0.005, 0.03, 0.005, 0.2;
  EXPECT_EQ(v.K[0], k1);
  EXPECT_EQ(v.K[1](0, 0), 0.501);
  EXPECT_EQ(v.K[2](1, 1), 0.101);
  EXPECT_EQ(v.K[3](2, 2), 0.202);
  EXPECT_EQ(v.Bh_nT[0], Vec3(4000, 2500, 1800));
  EXPECT_EQ(v.Bh_nT[2], Vec3(4003, 2492, 1800));
  EXPECT_EQ(v.Bh_nT[3], Vec3(4000, 2502, 1806));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(v.K[i], v.K[i].transpose()) << "K_" << i + 1;
  EXPECT_NO_THROW(v.Validate("lv2013"));
  const Vehicle p = VehiclePreset("lv2013");
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(p.K[i], v.K[i]);
    EXPECT_EQ(p.Bh_nT[i], v.Bh_nT[i]);
  }
}

TEST(Vehicle, UnknownPresetNamesTheValidOnes) {
  const std::string msg = InputErrorMessage([] { VehiclePreset("lv2014"); });
  EXPECT_TRUE(Contains(msg, "lv2014")) << msg;
  EXPECT_TRUE(Contains(msg, "lv2013")) << msg;
}

TEST(Vehicle, ValidateRejectsAsymmetricOrNonFiniteK) {
  Vehicle v = Lv2013Vehicle();
  v.K[2](0, 1) += 1e-6;
  const std::string msg = InputErrorMessage([&] { v.Validate("where"); });
  EXPECT_TRUE(Contains(msg, "where")) << msg;
  EXPECT_TRUE(Contains(msg, "sensor 3")) << msg;
  EXPECT_TRUE(Contains(msg, "symmetric")) << msg;

  Vehicle w = Lv2013Vehicle();
  w.K[1](2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(w.Validate("w"), InputError);
  Vehicle x = Lv2013Vehicle();
  x.Bh_nT[3][0] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(x.Validate("x"), InputError);
}

TEST(Vehicle, MeasureIsEq8) {
  Rng rng(305);
  const Vehicle v = RandomVehicle(rng);
  std::array<Vec3, 4> b;
  for (auto& x : b) x = RandomVec(rng, 5e4);
  const Vec3 driver = RandomVec(rng, 5e4);
  const auto m = v.Measure(b, driver);
  for (int i = 0; i < 4; ++i) {
    for (int r = 0; r < 3; ++r) {
      double expected = b[i][r] + v.Bh_nT[i][r];
      for (int c = 0; c < 3; ++c) expected += v.K[i](r, c) * driver[c];
      EXPECT_NEAR(m[i][r], expected, 1e-10) << i << "," << r;
    }
  }
}

TEST(Simulator, TrueSensorFieldsMatchIndependentComputation) {
  Rng rng(306);
  for (int trial = 0; trial < 10; ++trial) {
    const Scenario sc = RandomScenario(rng);
    const auto samples = Simulate(sc, 5, 40 + static_cast<std::uint64_t>(trial));
    for (const auto& smp : samples) {
      const auto mine = TrueFields(sc, smp.pose);
      const auto theirs = TrueSensorFields(sc, smp.pose);
      for (int i = 0; i < 4; ++i) EXPECT_LT(RelErr(theirs[i], mine[i]), 1e-13);
    }
  }
}

TEST(Simulator, GtrueIsBodyFrameGradientAtCentroid) {
  // d B_body / d x_body at the centroid, by central differences in body coordinates:
  // B_body(x) = R^T B_world(pos + R x).
  Rng rng(307);
  Scenario sc = Lv2013Scenario();
  sc.targets.push_back(Dipole{Vec3(-8, 5, 6), Vec3(-1000, 500, 2500)});
  const Vec3 centroid = Gradiometer::FromPositions(sc.positions_m).Centroid_m();
  const auto samples = Simulate(sc, 30, 5);
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const auto& smp = samples[s];
    const Mat3& r = smp.pose.body_to_ned;
    auto body_field = [&](const Vec3& x) -> Vec3 {
      return r.transpose() * DipoleField_nT(sc.targets, Vec3(smp.pose.position_m + r * x));
    };
    const double h = 1e-4;
    Mat3 fd;
    for (int c = 0; c < 3; ++c) {
      Vec3 e = Vec3::Zero();
      e[c] = h;
      fd.col(c) = (body_field(centroid + e) - body_field(centroid - e)) / (2 * h);
    }
    EXPECT_LT(RelErr(smp.gtrue, fd), 1e-6) << "sample " << s;
    // The earth field is uniform: it adds nothing to the tensors.
    EXPECT_LE((smp.gtrue - smp.gtrue.transpose()).norm(), 1e-12 * smp.gtrue.norm());
  }
}

TEST(Simulator, NoTargetMeansZeroTruthTensors) {
  Scenario sc = Lv2013Scenario();
  sc.targets.clear();
  for (const auto& smp : Simulate(sc, 20, 3)) {
    EXPECT_EQ(smp.gtrue, Mat3::Zero());
    // gref: differences of a uniform field, zero up to rounding of 5e4 nT readings.
    EXPECT_LT(smp.gref.norm(), 1e-9);
  }
}

TEST(Simulator, NoiseHasTheRequestedSigmaAndLeavesTheTrajectory) {
  Scenario sc = Lv2013Scenario();
  const auto clean = Simulate(sc, 400, 99);
  sc.noise.sigma_nT = 0.7;
  const auto noisy = Simulate(sc, 400, 99);
  double sum = 0, sum2 = 0;
  std::size_t n = 0;
  for (std::size_t s = 0; s < clean.size(); ++s) {
    EXPECT_EQ(clean[s].pose.body_to_ned, noisy[s].pose.body_to_ned);
    EXPECT_EQ(clean[s].pose.position_m, noisy[s].pose.position_m);
    EXPECT_EQ(clean[s].gref, noisy[s].gref);  // truth is noise-free
    EXPECT_EQ(clean[s].gtrue, noisy[s].gtrue);
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) {
        const double e = noisy[s].b_nT[i][c] - clean[s].b_nT[i][c];
        sum += e;
        sum2 += e * e;
        ++n;
      }
  }
  const double mean = sum / static_cast<double>(n);
  const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
  // n = 4800: standard error of the mean 0.01, relative standard error of sd ~1%.
  EXPECT_NEAR(mean, 0.0, 0.05);
  EXPECT_NEAR(sd, 0.7, 0.7 * 0.05);

  // A constant bias shifts each sensor's readings by exactly that vector.
  sc.noise.sigma_nT = 0.0;
  sc.noise.bias_nT = std::array<Vec3, 4>{Vec3(1, 2, 3), Vec3(-1, 0, 0), Vec3(0, 0.5, 0), Vec3(0, 0, 0)};
  const auto biased = Simulate(sc, 10, 99);
  for (std::size_t s = 0; s < biased.size(); ++s)
    for (int i = 0; i < 4; ++i)
      EXPECT_LT((biased[s].b_nT[i] - clean[s].b_nT[i] - (*sc.noise.bias_nT)[i]).norm(), 1e-9);
}

TEST(Simulator, SameSeedSameSamplesDifferentSeedDifferentSamples) {
  Scenario sc = Lv2013Scenario();
  sc.noise.sigma_nT = 1.0;
  const auto a = Simulate(sc, 30, 5), b = Simulate(sc, 30, 5), c = Simulate(sc, 30, 6);
  bool differs = false;
  for (std::size_t s = 0; s < a.size(); ++s) {
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a[s].b_nT[i], b[s].b_nT[i]);
    EXPECT_EQ(a[s].gref, b[s].gref);
    if (a[s].b_nT[0] != c[s].b_nT[0]) differs = true;
  }
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace gradcomp
