// The calibration models in the harness and in analyze (issue 13): calibration.model
// and run --model, every metric through the model, and what analyze says a model's
// data identify, against what the models' equations imply.
#include <gtest/gtest.h>

#include <cmath>

#include "cli_support.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/model_analysis.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::TempDir;

// The seed's vehicle with eddy currents on the smooth maneuver (their dB/dt is
// well sampled there), noise-free.
constexpr const char* kEddyExperiment = R"(
name = "eddy"
seed = 5
[array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
E_s = [[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
       [[1e-3, 5e-4, 0.0], [0.0, -5e-4, 2.5e-4], [0.0, 0.0, 1.5e-3]],
       [[-5e-4, 0.0, 1e-3], [5e-4, 5e-4, 0.0], [0.0, -1e-3, 0.0]],
       [[0.0, 1.5e-3, 0.0], [0.0, 1e-3, -5e-4], [5e-4, 0.0, -1e-3]]]
[trajectory]
kind = "smooth"
[calibration]
mode = ["reference"]
samples = 200
test_samples = 50
[estimators]
names = ["lls"]
)";

using test::RunTrialOf;

// With eddy currents present, the eddy model compensates the test rows to the accuracy
// of the central differences of dB1'/dt, all 63 parameters seen; the coefficients
// model, which has no eddy term, leaves the eddy field in.
TEST(ModelRuns, EddyModelCompensatesWhatTheCoefficientsCannot) {
  std::string with_eddy = kEddyExperiment;
  with_eddy.replace(with_eddy.find("[calibration]"), 13, "[calibration]\nmodel = \"eddy\"");
  const TrialOutput eddy = RunTrialOf(with_eddy);
  ASSERT_EQ(eddy.rows.size(), 1u);
  const TrialRow& e = eddy.rows[0];
  EXPECT_EQ(e.rank, 63);
  EXPECT_GT(e.comp_percent, 99.9) << e.message;
  EXPECT_LT(e.theta_err, 2e-2);
  const TrialOutput coefficients = RunTrialOf(kEddyExperiment);
  ASSERT_EQ(coefficients.rows.size(), 1u);
  const TrialRow& c = coefficients.rows[0];
  EXPECT_EQ(c.rank, 36);
  EXPECT_LT(c.comp_percent, 99.0);
  EXPECT_GT(e.comp_percent - c.comp_percent, 1.0);
}

// The physical model (seed eq. 14, physical_model.hpp): shifting B_1^h by v and every
// B_i^h by (I + k_i1) v, k_i1 = (K_i - K_1)(I + K_1)^-1, leaves every b_i1 and so every
// residual unchanged, at any point: analyze finds these three directions, built here
// from the K of its own estimate, among its null directions.
TEST(ModelRuns, AnalyzeFindsThePhysicalModelsConfoundedOffsets) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kEddyExperiment));
  ASSERT_EQ(RunCli(dir.path().string(), "simulate e.toml --samples 150 --out rec.csv").status, 0);
  const ExperimentConfig cfg = LoadExperiment(dir.File("e.toml"));
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  const Gradiometer grad = Gradiometer::FromPositions(cfg.scenario.positions_m);
  const CalibrationModel& physical = ModelByName("physical");
  const ModelAnalysisReport r = AnalyzeModel(physical, rec, grad, Mode::kReference, 1.0);
  EXPECT_LE(r.id.rank, 33);
  // Parameters: K1..K4 (xx xy xz yy yz zz), then B1h..B4h (x y z).
  const auto k_of = [&](int i) {
    const Eigen::VectorXd& p = r.estimate;
    const int o = 6 * i;
    Mat3 k;
    k << p[o], p[o + 1], p[o + 2], p[o + 1], p[o + 3], p[o + 4], p[o + 2], p[o + 4], p[o + 5];
    return k;
  };
  ASSERT_EQ(physical.Parameters()[24].name, "B1h_x");
  const Mat3 w = (Mat3::Identity() + k_of(0)).inverse();
  for (int axis = 0; axis < 3; ++axis) {
    const Vec3 v = Vec3::Unit(axis);
    Eigen::VectorXd shift = Eigen::VectorXd::Zero(physical.Dimension());  // physical units
    for (int i = 0; i < 4; ++i) shift.segment<3>(24 + 3 * i) = (Mat3::Identity() + (k_of(i) - k_of(0)) * w) * v;
    Eigen::VectorXd x = physical.ToInternal(shift);
    x.normalize();
    // The projector comes from the eigenvectors of J^T J, accurate to about
    // eps lambda_max / lambda_min(counted) = 1e-16 * 2e8 / 8e-5 ~ 3e-4 here.
    EXPECT_LT((r.id.projector * x).norm(), 1e-3) << "B^h shift along axis " << axis << " should be unobservable";
    // A difference of offsets is seen: the test can tell.
    Eigen::VectorXd diff = Eigen::VectorXd::Zero(physical.Dimension());
    diff[24 + 3 + axis] = 1.0;
    Eigen::VectorXd xd = physical.ToInternal(diff);
    xd.normalize();
    EXPECT_GT((r.id.projector * xd).norm(), 0.5);
  }
  // The command line says the same, names the model and exits 0; an unknown model is
  // bad input naming the valid ones.
  std::string out;
  ASSERT_EQ(RunCli(dir.path().string(), "analyze rec.csv --array e.toml --mode reference --model physical", &out)
                .status,
            0);
  EXPECT_TRUE(Contains(out, "model physical")) << out;
  EXPECT_TRUE(Contains(out, "B1h_")) << out;
  const auto bad = RunCli(dir.path().string(), "analyze rec.csv --array e.toml --mode reference --model kk");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(Contains(bad.err, "coefficients, physical, eddy")) << bad.err;
}

// run --model overrides calibration.model as if the file said it: the dry run accepts
// a model, refuses the seed's bounds with it (they are for the coefficients) and a
// file whose sweep already varies the model.
TEST(ModelRuns, RunModelOptionIsTheExperimentKey) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("t.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
  std::string out;
  ASSERT_EQ(RunCli(cwd, "run t.toml --model eddy --out a --quiet").status, 0);
  ASSERT_EQ(RunCli(cwd, "run t.toml --out b --quiet").status, 0);
  const std::string a = test::ReadFile(dir.File("a/trials.csv")), b = test::ReadFile(dir.File("b/trials.csv"));
  EXPECT_NE(a, b);
  EXPECT_TRUE(Contains(a, ",63,"));  // the eddy model's rank on random attitudes
  test::WriteFile(dir.File("p.toml"),
                  std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
  std::string text = test::ReadFile(dir.File("p.toml"));
  text.replace(text.find("bounds = \"none\""), 15, "bounds = \"paper\"");
  test::WriteFile(dir.File("p.toml"), text);
  const auto paper = RunCli(cwd, "run p.toml --model physical --dry-run");
  EXPECT_EQ(paper.status, 2);
  EXPECT_TRUE(Contains(paper.err, "calibration.bounds")) << paper.err;
  test::WriteFile(dir.File("s.toml"), std::string(test::kTinyExperiment) +
                                          "[estimators]\nnames = [\"lls\"]\n[sweep]\n\"calibration.model\" = "
                                          "[\"coefficients\", \"eddy\"]\n");
  const auto both = RunCli(cwd, "run s.toml --model eddy --dry-run");
  EXPECT_EQ(both.status, 2);
  EXPECT_TRUE(Contains(both.err, "[sweep]")) << both.err;
  EXPECT_EQ(RunCli(cwd, "run s.toml --dry-run").status, 0);
  // A scalar-magnetometer model has no modes and needs a scalar magnetometer, which
  // this gradiometer run does not simulate.
  const auto tl = RunCli(cwd, "run t.toml --model tolles-lawson --dry-run");
  EXPECT_EQ(tl.status, 2);
  EXPECT_TRUE(Contains(tl.err, "calibration.mode")) << tl.err;
  text = test::ReadFile(dir.File("t.toml"));
  text.erase(text.find("mode = ["), text.find("\n", text.find("mode = [")) - text.find("mode = [") + 1);
  test::WriteFile(dir.File("t.toml"), text);
  const auto no_scalar = RunCli(cwd, "run t.toml --model tolles-lawson --dry-run");
  EXPECT_EQ(no_scalar.status, 2);
  EXPECT_TRUE(Contains(no_scalar.err, "[scalar_magnetometer]")) << no_scalar.err;
}

}  // namespace
}  // namespace gradcomp
