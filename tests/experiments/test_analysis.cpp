// gradcomp analyze: the achievable fraction against what lls actually reaches.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "estimators/lls.hpp"
#include "experiments/run/analysis.hpp"
#include "experiments/run/metrics.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

Recording NoiseFreeNoTarget(std::size_t n, std::uint64_t seed) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField{50000, 60, -5};
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  return ToRecording(Simulate(sc, n, seed), "rec");
}

TEST(Analyze, AchievableFractionEqualsWhatLlsReaches) {
  const Recording rec = NoiseFreeNoTarget(120, 41);
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  for (Mode m : {Mode::kConstraint, Mode::kReference}) {
    const AnalysisReport a = Analyze(rec, grad, m, 0.0);
    ASSERT_TRUE(a.achievable_comp_percent.has_value());
    const CalibrationProblem p(rec, grad, m);
    const Theta lls = CalibrationProblem::FromInternal(SolveLeastSquaresMinNorm(p).x);
    const double reached = EvaluateCompensation(rec, grad, Coefficients::FromTheta(lls)).comp_percent;
    EXPECT_NEAR(*a.achievable_comp_percent, reached, 1e-6) << ToString(m);
  }
  // The constraint mode cannot reach 100 % on the lv2013 vehicle; the reference mode can.
  EXPECT_LT(*Analyze(rec, grad, Mode::kConstraint, 0.0).achievable_comp_percent, 90.0);
  EXPECT_NEAR(*Analyze(rec, grad, Mode::kReference, 0.0).achievable_comp_percent, 100.0, 1e-6);
}

TEST(Analyze, CommandPrintsJsonForAnyRecording) {
  test::TempDir dir;
  const std::string lv = test::Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(test::RunCli(dir.path().string(), "simulate " + lv + " --out rec.csv").status, 0);
  std::string out;
  ASSERT_EQ(test::RunCli(dir.path().string(), "analyze rec.csv --array " + lv + " --mode constraint --json", &out).status, 0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["rank"], 16);
  EXPECT_EQ(j["singular_values"].size(), 36u);
  EXPECT_FALSE(j["unobservable"].empty());
  EXPECT_TRUE(j["achievable_comp_percent"].is_number());
  // Without truth columns: no achievable fraction, still a report.
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  std::string text = "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n";
  for (std::size_t s = 0; s < rec.rows; ++s) {
    for (int i = 0; i < 12; ++i) {
      if (i) text += ',';
      text += std::to_string(rec.Row(s)[i]);
    }
    text += "\n";
  }
  test::WriteFile(dir.File("bare.csv"), text);
  ASSERT_EQ(test::RunCli(dir.path().string(), "analyze bare.csv --array " + lv + " --mode reference", &out).status, 0);
  EXPECT_TRUE(test::Contains(out, "rank 36 of 36"));
  EXPECT_TRUE(test::Contains(out, "needs gref_*"));
  const auto bad = test::RunCli(dir.path().string(), "analyze bare.csv --array " + lv + " --mode sideways");
  EXPECT_EQ(bad.status, 2);
}

// --first/--samples select the rows as calibrate does: 4 rows of random attitudes give
// [B1'; 1] full rank (4 x 9 = 36 in reference mode), 3 are too few; rows past the
// end are bad input naming the option.
TEST(Analyze, RowSelectionIsCalibratesOwn) {
  test::TempDir dir;
  const std::string lv = test::Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(test::RunCli(dir.path().string(), "simulate " + lv + " --out rec.csv").status, 0);
  std::string out;
  ASSERT_EQ(test::RunCli(dir.path().string(),
                         "analyze rec.csv --array " + lv + " --mode reference --first 10 --samples 4 --json", &out)
                .status,
            0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["samples"], 4);
  EXPECT_EQ(j["rank"], 36);
  EXPECT_EQ(test::RunCli(dir.path().string(), "analyze rec.csv --array " + lv + " --mode reference --samples 3").status,
            2);
  ASSERT_EQ(test::RunCli(dir.path().string(), "analyze rec.csv --array " + lv + " --mode reference --first 10 --json",
                         &out)
                .status,
            0);
  EXPECT_EQ(nlohmann::json::parse(out)["samples"], 140);
  const auto past = test::RunCli(dir.path().string(), "analyze rec.csv --array " + lv + " --mode reference --first 150");
  EXPECT_EQ(past.status, 2);
  EXPECT_TRUE(test::Contains(past.err, "--first")) << past.err;
}

}  // namespace
}  // namespace gradcomp
