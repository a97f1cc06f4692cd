// The N-sensor simulator and its hull vehicle (model/array_simulator.hpp): the induced
// field against the dipole of the source's magnetisation, the per-baseline coefficients
// derived on paper against the simulated readings, the shared poses of arrays flown on
// one seed, recordings of more than four sensors, and sources too close refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "model/array_simulator.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RelErr;

HullVehicle TwoSourceHull() {
  HullVehicle v;
  v.sources.push_back({Vec3(-2.5, 0.2, 0.3), 0.3, Vec3(0.6, 0.2, -0.3)});
  v.sources.push_back({Vec3(0.2, 2.1, -0.4), 0.1, Vec3::Zero()});
  return v;
}

ArrayScenario ScenarioOf(const ArrayGeometry& g, double sigma_nT) {
  ArrayScenario sc;
  sc.positions_m = PlaceArray(g, Vec3::Zero());
  sc.vehicle = TwoSourceHull();
  sc.targets = {Dipole{Vec3(0, 0, 15), Vec3(2e4, 1e4, 5e4)}};
  sc.trajectory.spread_m = 2.0;
  sc.sigma_nT = sigma_nT;
  return sc;
}

TEST(ArraySimulator, InducedFieldIsTheDipoleOfTheSourcesMagnetisation) {
  // A soft-iron body of polarisability alpha in field B carries m = alpha B / mu0: its
  // field at p (model/dipole.hpp, mu0 / 4pi (3 (m.u) u - m) / r^3) must be K(p) B.
  HullVehicle v;
  v.sources.push_back({Vec3(1.0, -2.0, 0.5), 0.4, Vec3::Zero()});
  Rng rng(7);
  const double mu0 = 4e-7 * kPi;
  for (int k = 0; k < 20; ++k) {
    const Vec3 p = test::RandomVec(rng, 1.0), b_nT = 5e4 * test::RandomUnit(rng);
    const Mat3 kp = v.InducedAt(p);
    const Vec3 m_Am2 = 0.4 * b_nT * 1e-9 / mu0;
    const Vec3 expected = DipoleField_nT(Dipole{v.sources[0].position_m, m_Am2}, p);
    EXPECT_LT(RelErr(Vec3(kp * b_nT), expected), 1e-12);
    EXPECT_LT((kp - kp.transpose()).norm(), 1e-15 * kp.norm());  // symmetric
    EXPECT_LT(std::abs(kp.trace()), 1e-15 * kp.norm());           // traceless (source-free)
  }
}

TEST(ArraySimulator, PerBaselineCoefficientsAsDerivedReproduceTheReadings) {
  // Noise-free: d_i - d_clean,i = k_i1 B_1' + b_i1 exactly, with k_i1 = (K_i - K_1)
  // (I + K_1)^-1 and b_i1 = B^h_i - B^h_1 - k_i1 B^h_1 (the header's derivation).
  const ArrayGeometry g = test::PresetArray(ArrayLayout::kCube);
  const ArrayScenario sc = ScenarioOf(g, 0.0);
  const Eigen::VectorXd theta = TrueArrayCoefficients(sc.vehicle, sc.positions_m);
  ASSERT_EQ(theta.size(), 12 * 7);
  const int m = 7;
  double worst = 0, scale = 0;
  for (const ArraySample& s : SimulateArray(sc, 50, 3)) {
    for (int i = 1; i < 8; ++i)
      for (int r = 0; r < 3; ++r) {
        const double interference = (s.b_nT[static_cast<std::size_t>(i)][r] - s.b_nT[0][r]) -
                                    (s.clean_nT[static_cast<std::size_t>(i)][r] - s.clean_nT[0][r]);
        double model = theta[9 * m + m * r + (i - 1)];
        for (int c = 0; c < 3; ++c) model += theta[3 * m * r + 3 * (i - 1) + c] * s.b_nT[0][c];
        worst = std::max(worst, std::abs(interference - model));
        scale = std::max(scale, std::abs(interference));
      }
  }
  EXPECT_GT(scale, 1.0);  // the hull interferes by more than 1 nT
  EXPECT_LT(worst, 1e-9 * scale);
}

TEST(ArraySimulator, ArraysOnOneSeedFlyTheSamePosesAndNoiseMovesNothingElse) {
  const ArrayScenario a = ScenarioOf(test::PresetArray(ArrayLayout::kTrirectangular), 0.0);
  const ArrayScenario b = ScenarioOf(test::PresetArray(ArrayLayout::kCross, true), 1.0);
  const std::vector<ArraySample> sa = SimulateArray(a, 30, 11), sb = SimulateArray(b, 30, 11);
  ArrayScenario a_noisy = a;
  a_noisy.sigma_nT = 1.0;
  const std::vector<ArraySample> sn = SimulateArray(a_noisy, 30, 11);
  double noise2 = 0;
  for (std::size_t s = 0; s < sa.size(); ++s) {
    EXPECT_EQ(sa[s].pose.body_to_ned, sb[s].pose.body_to_ned);
    EXPECT_EQ(sa[s].pose.position_m, sb[s].pose.position_m);
    EXPECT_EQ(sa[s].clean_nT[0], sn[s].clean_nT[0]);
    for (std::size_t i = 0; i < 4; ++i) noise2 += (sn[s].b_nT[i] - sa[s].b_nT[i]).squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(noise2 / (30.0 * 12.0)), 1.0, 0.15);  // sigma per axis
}

TEST(ArraySimulator, RecordingsHoldMoreThanFourSensors) {
  const ArrayGeometry g = test::PresetArray(ArrayLayout::kCube);
  const std::vector<ArraySample> samples = SimulateArray(ScenarioOf(g, 0.5), 10, 5);
  const Recording rec = ToArrayRecording(samples, g, "cube");
  EXPECT_EQ(rec.sensors, 8);
  EXPECT_EQ(rec.BWidth(), 24u);
  ASSERT_EQ(rec.b_nT.size(), 240u);
  for (std::size_t s = 0; s < 10; ++s)
    for (int i = 0; i < 8; ++i) EXPECT_EQ(rec.B(s, i), samples[s].b_nT[static_cast<std::size_t>(i)]);
  const Recording part = rec.Slice(4, 3);
  EXPECT_EQ(part.B(1, 7), rec.B(5, 7));
  // gref_*: the generalised difference algorithm on the clean fields, close to the
  // analytic tensor at the centroid for a target 15 m away (curvature over 1 m).
  for (std::size_t s = 0; s < 10; ++s) EXPECT_LT(RelErr(rec.Gref(s), rec.Gtrue(s)), 0.15);
  // Fewer than four sensors keep the four-sensor width, NaN beyond.
  const ArrayGeometry pair = test::PresetArray(ArrayLayout::kAxial);
  const Recording two = ToArrayRecording(SimulateArray(ScenarioOf(pair, 0.0), 3, 5), pair, "axial");
  EXPECT_EQ(two.BWidth(), 12u);
  EXPECT_TRUE(std::isnan(two.B(2, 3)[0]));
  EXPECT_TRUE(two.B(2, 1).allFinite());
}

TEST(ArraySimulator, NSensorFilesAreReadWhenACommandAsksForTheirSensors) {
  // CSV: b1x..b8z read with min_sensors = 8; a four-sensor read ignores b5x.. as unknown
  // columns; a missing column of a needed sensor is named.
  std::string header = "t";
  for (int k = 0; k < 8; ++k)
    for (int a = 0; a < 3; ++a) header += fmt::format(",{}", SensorColumnName(k, a));
  std::string row1 = "0", row2 = "0.1";
  for (int i = 0; i < 24; ++i) row1 += fmt::format(",{}", 100 + i), row2 += fmt::format(",{}", -i - 0.5);
  const std::string text = header + "\n" + row1 + "\n" + row2 + "\n";
  ReadOptions eight;
  eight.min_sensors = 8;
  const Recording r8 = ParseRecordingCsv(text, "cube.csv", eight);
  EXPECT_EQ(r8.sensors, 8);
  EXPECT_EQ(r8.B(0, 7), Vec3(121, 122, 123));
  EXPECT_EQ(r8.B(1, 4), Vec3(-12.5, -13.5, -14.5));
  const Recording r4 = ParseRecordingCsv(text, "cube.csv");
  EXPECT_EQ(r4.sensors, 4);
  EXPECT_EQ(r4.BWidth(), 12u);
  EXPECT_EQ(r4.B(0, 3), Vec3(109, 110, 111));
  std::string gap = text;
  gap.replace(gap.find(",b7y"), 4, ",b7q");
  const std::string msg = InputErrorMessage([&] { ParseRecordingCsv(gap, "cube.csv", eight); });
  EXPECT_TRUE(Contains(msg, "missing column(s) b7y")) << msg;
  EXPECT_TRUE(Contains(msg, "b1..b8")) << msg;

  // HDF5: an N-sensor recording written and read back bit for bit (the direct reads too).
  const ArrayGeometry g = test::PresetArray(ArrayLayout::kCube);
  Recording rec = ToArrayRecording(SimulateArray(ScenarioOf(g, 0.5), 200, 6), g, "cube");
  test::TempDir dir;
  const std::string path = dir.File("cube.h5");
  WriteRecordingHdf5(path, rec);
  const Recording back = ReadRecording(path, eight);
  ASSERT_EQ(back.rows, rec.rows);
  EXPECT_EQ(back.sensors, 8);
  EXPECT_EQ(back.b_nT, rec.b_nT);
  EXPECT_EQ(back.gref, rec.gref);
  EXPECT_EQ(back.gtrue, rec.gtrue);
  // Its array (the eight corners) travels in the '# array positions_m' comment, through
  // the HDF5 and the CSV writer alike, once.
  ASSERT_TRUE(back.has_array);
  EXPECT_EQ(back.array_positions_m, g.positions_m());
  const std::string csv = dir.File("cube.csv");
  WriteRecordingCsv(csv, rec);
  const Recording from_csv = ReadRecording(csv, eight);
  EXPECT_EQ(from_csv.array_positions_m, g.positions_m());
  EXPECT_EQ(std::count_if(from_csv.comments.begin(), from_csv.comments.end(),
                          [](const std::string& c) { return Contains(c, "array positions_m"); }),
            1);
  EXPECT_FALSE(FourSensorArray(from_csv).has_value());  // not the seed's four
  // A comment of a whole number of sensors (2 to 16) or none.
  const std::string bad = "# array positions_m = [[0, 0, 0], [1, 0, 0], [0, 1]]\nt,b1x,b1y,b1z\n0,1,2,3\n";
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ParseRecordingCsv(bad, "bad.csv"); }), "3 per sensor"));
  const std::string one = "# array positions_m = [[0, 0, 0]]\nt,b1x,b1y,b1z\n0,1,2,3\n";
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ParseRecordingCsv(one, "one.csv"); }), "2 to 16 sensors"));
}

TEST(ArraySimulator, SourcesTooCloseOrUnphysicalAreRefused) {
  const ArrayGeometry g = test::PresetArray(ArrayLayout::kCube);
  HullVehicle v;
  v.sources.push_back({Vec3(0.55, 0.5, 0.5), 0.1, Vec3::Zero()});  // 0.05 m from the cube's corner
  const std::string msg = InputErrorMessage([&] { v.Validate("hull", PlaceArray(g, Vec3::Zero())); });
  EXPECT_TRUE(Contains(msg, "hull source 1")) << msg;
  EXPECT_TRUE(Contains(msg, "from sensor 8")) << msg;
  v.sources[0] = {Vec3(3, 0, 0), -0.1, Vec3::Zero()};
  EXPECT_TRUE(Contains(InputErrorMessage([&] { v.Validate("hull", PlaceArray(g, Vec3::Zero())); }), "polarisability_m3"));
}

}  // namespace
}  // namespace gradcomp
