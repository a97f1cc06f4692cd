// The simulator's scalar magnetometer (Vehicle::ScalarMagnetometer): f = |B_1| +
// Tolles-Lawson interference from sensor 1's recorded readings + its own noise,
// checked against the Tolles-Lawson terms written out by hand, and the recording
// columns f_nT, fref_nT through the writer and the reader.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "model/io/recording_csv.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::TempDir;

Scenario SmoothScenario() {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.trajectory.kind = TrajectoryKind::kSmooth;
  sc.trajectory.period_s = 4.0;
  sc.trajectory.roll_amplitude_deg = 15.0;
  return sc;
}

// Permanent and induced terms only (no derivatives): per sample, with c = b1'/|b1'| and
// S = Bt_scale, f - |B_1| = p . c + i_xx cx Bx/S + i_xy cx By/S + i_yz cy Bz/S.
TEST(ScalarMagnetometer, InterferenceIsTheTollesLawsonSumOfTheRecordedReadings) {
  Scenario sc = SmoothScenario();
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kPermanent, TlTerm::kInduced5};
  m.design.bt_scale_nT = 40000.0;
  // cx cy cz | cx*Bx cx*By cx*Bz cy*By cy*Bz
  m.coefficients_nT = {3.0, -2.0, 1.0, 20.0, 7.0, 0.0, 0.0, -5.0};
  sc.vehicle.scalar = m;
  const std::vector<SimulatedSample> s = Simulate(sc, 60, 11);
  for (const SimulatedSample& smp : s) {
    const Vec3& b = smp.b_nT[0];
    const double bt = b.norm(), S = 40000.0;
    const Vec3 c = b / bt;
    const double expected = 3.0 * c.x() - 2.0 * c.y() + c.z() + 20.0 * c.x() * b.x() / S + 7.0 * c.x() * b.y() / S -
                            5.0 * c.y() * b.z() / S;
    EXPECT_NEAR(smp.f_nT - smp.fref_nT, expected, 1e-9);
    // No target: the true field at sensor 1 is the earth's.
    EXPECT_NEAR(smp.fref_nT, sc.background.intensity_nT, 1e-6);
  }
}

// Eddy terms use per-sample central differences (one-sided at the ends) of the recorded
// b1': with a single eddy column cx*dBx/S the interference at an inner sample is
// cx (b1x[s+1] - b1x[s-1]) / 2 / S times the coefficient.
TEST(ScalarMagnetometer, EddyTermsUsePerSampleDifferences) {
  Scenario sc = SmoothScenario();
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kEddy3};  // cx*dBx, cy*dBy, cz*dBz
  m.coefficients_nT = {500.0, 0.0, 0.0};
  sc.vehicle.scalar = m;
  const std::vector<SimulatedSample> s = Simulate(sc, 40, 3);
  for (std::size_t k = 1; k + 1 < s.size(); ++k) {
    const Vec3& b = s[k].b_nT[0];
    const double d = (s[k + 1].b_nT[0].x() - s[k - 1].b_nT[0].x()) / 2.0;
    EXPECT_NEAR(s[k].f_nT - s[k].fref_nT, 500.0 * b.x() / b.norm() * d / 50000.0, 1e-9) << "sample " << k;
  }
  const double d0 = s[1].b_nT[0].x() - s[0].b_nT[0].x();
  EXPECT_NEAR(s[0].f_nT - s[0].fref_nT, 500.0 * s[0].b_nT[0].x() / s[0].b_nT[0].norm() * d0 / 50000.0, 1e-9);
}

// The scalar magnetometer's noise has its own stream: the vector readings do not move,
// and f - fref - interference has the sigma asked for.
TEST(ScalarMagnetometer, NoiseHasItsOwnStreamAndSigma) {
  Scenario sc = SmoothScenario();
  sc.noise.sigma_nT = 0.5;
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kPermanent};
  m.coefficients_nT = {1.0, 2.0, 3.0};
  const std::vector<SimulatedSample> without = Simulate(sc, 2000, 5);
  sc.vehicle.scalar = m;
  sc.noise.f_sigma_nT = 0.0;
  const std::vector<SimulatedSample> clean = Simulate(sc, 2000, 5);
  sc.noise.f_sigma_nT = 2.0;
  const std::vector<SimulatedSample> noisy = Simulate(sc, 2000, 5);
  double ss = 0;
  for (std::size_t k = 0; k < noisy.size(); ++k) {
    for (int i = 0; i < 4; ++i) EXPECT_EQ(noisy[k].b_nT[i], without[k].b_nT[i]);
    EXPECT_TRUE(std::isnan(without[k].f_nT));
    const double e = noisy[k].f_nT - clean[k].f_nT;
    ss += e * e;
  }
  // 2000 draws: the sample std is within 5 % of sigma (its relative std is 1.6 %).
  EXPECT_NEAR(std::sqrt(ss / 2000.0), 2.0, 0.1);
}

// simulate's CSV carries f_nT and fref_nT, and the reader reads them back exactly.
TEST(ScalarMagnetometer, RecordingColumnsRoundTrip) {
  Scenario sc = SmoothScenario();
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kPermanent, TlTerm::kBias};
  m.coefficients_nT = {4.0, -1.0, 2.0, 7.5};
  sc.vehicle.scalar = m;
  sc.noise.f_sigma_nT = 0.3;
  const std::vector<SimulatedSample> s = Simulate(sc, 25, 9);
  TempDir dir;
  WriteRecordingCsv(dir.File("r.csv"), s);
  const Recording rec = ReadRecordingCsv(dir.File("r.csv"));
  ASSERT_TRUE(rec.has_f);
  ASSERT_TRUE(rec.has_fref);
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_EQ(rec.f_nT[k], s[k].f_nT);
    EXPECT_EQ(rec.fref_nT[k], s[k].fref_nT);
  }
  const Recording mem = ToRecording(s, "mem");
  EXPECT_TRUE(mem.has_f && mem.has_fref);
  EXPECT_EQ(mem.f_nT, rec.f_nT);
  // Without a scalar magnetometer neither column is written.
  sc.vehicle.scalar.reset();
  WriteRecordingCsv(dir.File("plain.csv"), Simulate(sc, 5, 9));
  const Recording plain = ReadRecordingCsv(dir.File("plain.csv"));
  EXPECT_FALSE(plain.has_f);
  EXPECT_FALSE(plain.has_fref);
}

// Vehicle::Validate refuses coefficients that do not match the terms' columns.
TEST(ScalarMagnetometer, ValidateNamesTheColumns) {
  Vehicle v = Lv2013Vehicle();
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kPermanent, TlTerm::kInduced3};
  m.coefficients_nT = {1.0, 2.0};
  v.scalar = m;
  const std::string msg = test::InputErrorMessage([&] { v.Validate("vehicle"); });
  EXPECT_TRUE(test::Contains(msg, "6 design columns")) << msg;
  EXPECT_TRUE(test::Contains(msg, "cx*Bx")) << msg;
}

}  // namespace
}  // namespace gradcomp
