// gradcomp analyze: the achievable fraction against what lls actually reaches.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "estimators/lls.hpp"
#include "experiments/run/analysis.hpp"
#include "experiments/run/metrics.hpp"
#include "experiments/run/mode_evaluation.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

Recording NoiseFreeNoTarget(std::size_t n, std::uint64_t seed) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField::Constant(50000, 60, -5);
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
// 50 rows flown on one survey line (phi constant without a target), then 50 rows at
// random attitudes.
Recording StillThenTurning(bool with_target) {
  Scenario still;
  still.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  still.vehicle = Lv2013Vehicle();
  still.background = EarthField::Constant(50000, 60, -5);
  if (with_target) still.targets.push_back(Dipole{Vec3(0, 0, 30), Vec3(2e4, 1e4, 5e4)});
  still.trajectory.kind = TrajectoryKind::kSurvey;
  still.trajectory.lines = 1;
  Scenario turning = still;
  turning.trajectory.kind = TrajectoryKind::kRandomAttitude;
  std::vector<SimulatedSample> samples = Simulate(still, 50, 6);
  const std::vector<SimulatedSample> more = Simulate(turning, 50, 7);
  samples.insert(samples.end(), more.begin(), more.end());
  return ToRecording(samples, "rows");
}

TEST(Harness, IdentifiabilityComesFromTheCalibrationRowsAlone) {
  // A trial's rank, bound and bias must be those of the 50 rows it calibrates on, not of
  // the recording with its test rows.
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  const Theta truth = TrueCoefficients(Lv2013Vehicle()).ToTheta();
  for (bool with_target : {false, true}) {
    const Recording all = StillThenTurning(with_target);
    const Recording test = all.Slice(50, 50);
    const ModeData data{all, test, grad, Lv2013Vehicle(), 50, 1.0};
    for (Mode m : {Mode::kReference, Mode::kConstraint}) {
      const std::string what = fmt::format("{}, target {}", ToString(m), with_target);
      const auto eval = EvaluateMode(CoefficientsModel(), m, data);
      const CalibrationProblem calibration(all, grad, m, 0, 50), every_row(all, grad, m);
      if (!with_target) {  // phi constant: rank 9 / 4 on the calibration rows, 36 / 16 on all
        EXPECT_EQ(eval->rank, m == Mode::kReference ? 9 : 4) << what;
        EXPECT_EQ(AnalyzeIdentifiability(every_row).rank, m == Mode::kReference ? 36 : 16) << what;
      }
      // The bound and the bias of the calibration rows, relative to the truth's
      // identifiable part there; the same figures of every row differ.
      const Identifiability id = AnalyzeIdentifiability(calibration);
      const double norm = CalibrationProblem::ToInternal(ProjectTheta(id, truth)).norm();
      const double crlb = std::sqrt(CramerRaoBound(calibration, 1.0).mse_internal) / norm;
      EXPECT_NEAR(eval->crlb_theta, crlb, 1e-12 * crlb) << what;
      const double norm_all =
          CalibrationProblem::ToInternal(ProjectTheta(AnalyzeIdentifiability(every_row), truth)).norm();
      EXPECT_GT(std::abs(std::sqrt(CramerRaoBound(every_row, 1.0).mse_internal) / norm_all - crlb), 0.1 * crlb)
          << what;
      std::vector<Mat3> g_ext;
      for (std::size_t s = 0; s < 50; ++s) g_ext.push_back(all.Gref(s));
      const double bias = ModelErrorBias(calibration, g_ext).norm() / norm;
      EXPECT_NEAR(eval->bias_theta, bias, 1e-12 * (1 + bias)) << what;
      if (with_target && m == Mode::kConstraint) {
        EXPECT_GT(bias, 0) << what;
      }
    }
  }
}

TEST(Analyze, ReportsTheModelErrorBiasBesideTheBound) {
  // Noise-free with a target: the constraint-mode lls error on the identifiable subspace is
  // the model error's bias analyze reports; the reference mode has none; no gref_*, no bias.
  const Recording rec = StillThenTurning(/*with_target=*/true);
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  const Theta truth = TrueCoefficients(Lv2013Vehicle()).ToTheta();
  const AnalysisReport c = Analyze(rec, grad, Mode::kConstraint, 1.0);
  ASSERT_TRUE(c.model_error_bias_internal.has_value());
  const CalibrationProblem p(rec, grad, Mode::kConstraint);
  const Vector36 error =
      SolveLeastSquaresMinNorm(p).x - CalibrationProblem::ToInternal(ProjectTheta(c.id, truth));
  EXPECT_GT(error.norm(), 0);
  EXPECT_NEAR(*c.model_error_bias_internal, error.norm(), 1e-8 * error.norm());
  EXPECT_TRUE(test::Contains(ToText(c), "model-error bias")) << ToText(c);
  EXPECT_EQ(nlohmann::json::parse(ToJson(c))["model_error_bias_internal"].get<double>(), *c.model_error_bias_internal);
  EXPECT_EQ(*Analyze(rec, grad, Mode::kReference, 1.0).model_error_bias_internal, 0.0);
  Recording no_ref = rec;
  no_ref.has_gref = false;
  no_ref.gref.clear();
  EXPECT_FALSE(Analyze(no_ref, grad, Mode::kConstraint, 1.0).model_error_bias_internal.has_value());
}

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

// Sums over blocks, joined in order, against the same quantities computed over all rows
// at once: the spread of B1's direction (two passes: mean, then the scatter about it),
// the attitude's range, the model error's sum and the predicted compensation error of
// every sample. 150 000 rows: three blocks, the last one short.
TEST(Analyze, BlockSumsEqualTheWholeRecordingsFigures) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField::Constant(50000, 60, -5);
  sc.targets.push_back(Dipole{Vec3(0, 0, 30), Vec3(2e4, 1e4, 5e4)});
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  const Recording rec = ToRecording(Simulate(sc, 150000, 3), "rec");
  ASSERT_TRUE(rec.has_attitude && rec.has_gref);
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  const std::size_t first = 7;
  std::size_t rows = 0;
  const AnalysisSums sums =
      SumForAnalysis(InMemoryPass(rec), grad, Mode::kConstraint, true, true, first, 0, &rows);
  EXPECT_EQ(rows, rec.rows);
  const std::size_t n = rec.rows - first;
  ASSERT_EQ(sums.samples(), n);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (std::size_t s = first; s < rec.rows; ++s) mean += rec.B(s, 0).normalized();
  mean /= static_cast<double>(n);
  Mat3 m2 = Mat3::Zero();
  for (std::size_t s = first; s < rec.rows; ++s) {
    const Vec3 d = rec.B(s, 0).normalized();
    m2 += (d - mean) * (d - mean).transpose();
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], rec.attitude[3 * s + c]), hi[c] = std::max(hi[c], rec.attitude[3 * s + c]);
  }
  EXPECT_LT((sums.direction_mean - mean).norm(), 1e-12);
  EXPECT_LT((sums.direction_m2 - m2).norm(), 1e-9 * m2.norm());
  EXPECT_EQ(sums.attitude_lo, lo);
  EXPECT_EQ(sums.attitude_hi, hi);
  const CalibrationProblem p(rec, grad, Mode::kConstraint, first, n);
  std::vector<Mat3> g_ext;
  for (std::size_t s = first; s < rec.rows; ++s) g_ext.push_back(rec.Gref(s));
  const double bias = ModelErrorBias(p, g_ext).norm();
  EXPECT_GT(bias, 0);
  EXPECT_NEAR(ModelErrorBias(p, sums.phi_gref).norm(), bias, 1e-9 * bias);
  const CramerRao crlb = CramerRaoBound(p, 1.0);
  double mse = 0;
  for (std::size_t s = 0; s < n; ++s) mse += PredictedCompensationMse(p, crlb, p.Phi(s));
  EXPECT_NEAR(PredictedCompensationMseSum(p, crlb, p.Gram()), mse, 1e-9 * mse);
  // The reference mode's statistics beside the constraint mode's: those the reference fit needs.
  const CalibrationProblem ref(rec, grad, Mode::kReference, first, n);
  EXPECT_EQ(CalibrationProblem(sums.reference, grad, Mode::kReference, true).SyyMat(), ref.SyyMat());
}

// The command reads a recording chunk by chunk (CSV or HDF5) and gives, to the last bit,
// the report of the recording read whole (--skip-bad-rows reads it whole), with --first
// not on a chunk boundary and more rows than one chunk.
TEST(Analyze, CommandStreamsTheRecordingWithTheSameReport) {
  test::TempDir dir;
  const std::string lv = test::Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(test::RunCli(dir.path().string(), "simulate " + lv + " --samples 70000 --out rec.csv").status, 0);
  ASSERT_EQ(test::RunCli(dir.path().string(), "simulate " + lv + " --samples 70000 --format hdf5 --out rec.h5").status,
            0);
  for (const char* mode : {"constraint", "reference"}) {
    const std::string args = std::string(" --array ") + lv + " --mode " + mode + " --first 1001 --json";
    std::string streamed, whole, hdf5;
    ASSERT_EQ(test::RunCli(dir.path().string(), "analyze rec.csv" + args, &streamed).status, 0);
    ASSERT_EQ(test::RunCli(dir.path().string(), "analyze rec.csv --skip-bad-rows" + args, &whole).status, 0);
    ASSERT_EQ(test::RunCli(dir.path().string(), "analyze rec.h5" + args, &hdf5).status, 0);
    auto j = nlohmann::json::parse(streamed);
    EXPECT_EQ(j["samples"], 70000 - 1001);
    EXPECT_TRUE(j["achievable_comp_percent"].is_number());
    EXPECT_EQ(j, nlohmann::json::parse(whole)) << mode;
    auto h = nlohmann::json::parse(hdf5);
    h["source"] = j["source"];
    EXPECT_EQ(j, h) << mode;
  }
  // Rows past the end: exit 2 naming the option, after the stream's first pass.
  const auto bad = test::RunCli(dir.path().string(), "analyze rec.h5 --array " + lv + " --mode constraint --first 70000");
  EXPECT_EQ(bad.status, 2);
}

}  // namespace
}  // namespace gradcomp
