// Plausible and possible ranges of physical quantities, and the unit a number looks like.
#include <gtest/gtest.h>

#include <cmath>

#include "model/common.hpp"
#include "model/plausibility.hpp"
#include "model/recording.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;

TEST(Plausibility, EarthFieldInMicroteslaIsNamed) {
  // 48 read as nT: 48 uT = 48000 nT would be a plausible field.
  const std::string w = CheckPlausible(Quantity::kEarthField_nT, 48, "exp.toml:8: background.intensity_nT");
  EXPECT_TRUE(Contains(w, "exp.toml:8: background.intensity_nT")) << w;
  EXPECT_TRUE(Contains(w, "µT: 48 µT is 48000 nT")) << w;
  EXPECT_EQ(CheckPlausible(Quantity::kEarthField_nT, 50000, "x"), "");
  EXPECT_EQ(CheckPlausible(Quantity::kEarthField_nT, 0, "x"), "");  // zero: "no field"
}

TEST(Plausibility, OtherUnitsOfAField) {
  // 0.5 G = 50000 nT; 5e7 pT = 50000 nT; 5e-5 T = 50000 nT.
  EXPECT_TRUE(Contains(FieldUnitGuess(Quantity::kEarthField_nT, 0.5), "gauss")) << FieldUnitGuess(Quantity::kEarthField_nT, 0.5);
  EXPECT_TRUE(Contains(FieldUnitGuess(Quantity::kRecordedField_nT, 5e7), "pT"));
  EXPECT_EQ(FieldUnitGuess(Quantity::kRecordedField_nT, 5e-5).substr(0, 3), "T: ");
  EXPECT_EQ(FieldUnitGuess(Quantity::kEarthField_nT, 50000), "");
  // Not a field: no unit is guessed, only the range said.
  EXPECT_EQ(FieldUnitGuess(Quantity::kInducedCoefficient, 5), "");
}

TEST(Plausibility, ImplausibleWarnsImpossibleRefuses) {
  // K entries: the seed's 0.5 is plausible, 5 warns, 100 is refused.
  EXPECT_EQ(CheckPlausible(Quantity::kInducedCoefficient, 0.5, "K"), "");
  EXPECT_TRUE(Contains(CheckPlausible(Quantity::kInducedCoefficient, 5, "K"), "outside the plausible 0 to 1"));
  try {
    CheckPlausible(Quantity::kInducedCoefficient, 100, "exp.toml:12: vehicle.K");
    FAIL() << "K = 100 accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "exp.toml:12: vehicle.K")) << e.what();
    EXPECT_TRUE(Contains(e.what(), "not possible: at most 10")) << e.what();
  }
  EXPECT_THROW(CheckPlausible(Quantity::kSensorNoise_nT, std::nan(""), "sigma"), InputError);
  // Negative values are judged by magnitude.
  EXPECT_EQ(CheckPlausible(Quantity::kInducedCoefficient, -0.3, "K"), "");
  EXPECT_NE(CheckPlausible(Quantity::kBaseline_m, 0.01, "baseline_m"), "");  // 1 cm: implausible
}

// A recording of `rows` rows whose sensor 1 reads (x, 0, 0) nT and f_nT = f.
Recording Constant(std::size_t rows, double x, double f) {
  Recording r;
  r.rows = rows;
  r.b_nT.assign(12 * rows, 0.0);
  for (std::size_t s = 0; s < rows; ++s) r.b_nT[12 * s] = x;
  r.has_f = true;
  r.f_nT.assign(rows, f);
  return r;
}

TEST(Plausibility, RecordingLevelsAreRootMeanSquares) {
  // Rows reading 30000 and 40000 nT: RMS sqrt((3e4^2 + 4e4^2) / 2) = 35355.34 nT.
  Recording r = Constant(2, 30000, 50);
  r.b_nT[12] = 40000;
  const RecordingFieldLevels l = FieldLevels(r, 0, 2);
  EXPECT_NEAR(l.sensor1_rms_nT, std::sqrt((3e4 * 3e4 + 4e4 * 4e4) / 2), 1e-9);
  EXPECT_NEAR(l.f_rms_nT, 50, 1e-12);
  EXPECT_NEAR(FieldLevels(r, 1, 1).sensor1_rms_nT, 40000, 1e-9);  // the rows asked for only
  // The vector field is plausible, the scalar one looks like uT.
  const std::vector<std::string> w = FieldLevelWarnings(l, "rec.csv");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_TRUE(Contains(w[0], "rec.csv: the RMS scalar field of 50 nT")) << w[0];
  EXPECT_TRUE(Contains(w[0], "µT")) << w[0];
  EXPECT_TRUE(FieldLevelWarnings(FieldLevels(Constant(3, 50000, 50000), 0, 3), "r").empty());
}

}  // namespace
}  // namespace gradcomp
