// Experiments of a hull vehicle ([[source]] tables, issue 19): the harness on arrays of
// any number of sensors and the layout presets, against what the physics and the modes'
// derivations say (per-baseline coefficients exact for the hull, the rank of each mode
// per preset, the target located exactly from perfectly compensated differences).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_support.hpp"
#include "estimators/array_model.hpp"
#include "experiments/config/config.hpp"
#include "experiments/run/hull_trial.hpp"
#include "experiments/run/trial.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::RunTrialOf;
using test::TempDir;

// A hull of two induced and two permanent sources carrying a 1 m array (LAYOUT), no
// target and no noise unless a test adds them.
constexpr const char* kHullExperiment = R"(
name = "hull"
seed = 11
array_centre_m = [0.2, 0.0, 0.1]
[array]
layout = "LAYOUT"
baseline_m = 1.0
[[source]]
position_m = [-2.5, 0.2, 0.3]
polarisability_m3 = 0.3
moment_Am2 = [0.6, 0.2, -0.3]
[[source]]
position_m = [2.2, -0.3, 0.2]
polarisability_m3 = 0.25
[[source]]
position_m = [0.2, 1.9, -0.2]
moment_Am2 = [-0.1, 0.3, 0.2]
[background]
intensity_nT = 50000.0
inclination_deg = 60.0
declination_deg = -5.0
[trajectory]
kind = "random_attitude"
spread_m = 2.0
[calibration]
mode = ["constraint", "reference"]
samples = 150
test_samples = 40
[estimators]
names = ["lls"]
)";

std::string Hull(const std::string& layout, const std::string& from = "", const std::string& to = "") {
  std::string t = kHullExperiment;
  t.replace(t.find("LAYOUT"), 6, layout);
  if (!from.empty()) {
    const std::size_t p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    if (p != std::string::npos) t.replace(p, from.size(), to);
  }
  return t;
}

ExperimentConfig ParseHull(const std::string& text) { return ParseExperiment(toml::parse(text), "hull.toml"); }

const TrialRow& RowOf(const TrialOutput& out, Mode mode) {
  for (const TrialRow& r : out.rows)
    if (r.mode.mode == mode) return r;
  ADD_FAILURE() << "no row of mode " << ToString(mode);
  return out.rows.front();
}

TEST(HullRuns, TheArrayIsPlacedAndTheModelIsItsPerBaselineCoefficients) {
  const ExperimentConfig cfg = ParseHull(Hull("cube"));
  ASSERT_TRUE(cfg.hull.has_value());
  EXPECT_EQ(cfg.hull->geometry.sensors(), 8);
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : cfg.hull->positions_m) centroid += p / 8.0;
  EXPECT_LT((centroid - Vec3(0.2, 0.0, 0.1)).norm(), 1e-12);
  EXPECT_EQ(cfg.calibration.model->Name(), "array-coefficients");
  EXPECT_EQ(cfg.calibration.model->Parameters().size(), 84u);  // 12 (N - 1)
  EXPECT_EQ(cfg.calibration.bounds, BoundsChoice::kNone);
  // N positions of any count work as well as a preset.
  const ExperimentConfig five = ParseHull(Hull("cube", "layout = \"cube\"\nbaseline_m = 1.0",
                                               "positions_m = [[0,0,0],[1,0,0],[0,1,0],[0,0,1],[1,1,1]]"));
  EXPECT_EQ(five.hull->geometry.sensors(), 5);
}

// The modes' ranks on the hull's data are the ones derived for each preset
// (estimators/array_identifiability.hpp; the trirectangular's 16 of 36 is the seed's
// constraint mode), and noise-free, with no target (the clean differences vanish, so the
// reference tensor is exact), the reference mode recovers the hull's coefficients and
// compensates everything.
TEST(HullRuns, RanksPerPresetAndAnExactReferenceCalibration) {
  struct Case {
    const char* layout;
    int unknowns, constraint_rank;
  };
  for (const Case& c : {Case{"trirectangular", 36, 16}, Case{"cube", 84, 64}, Case{"cross", 36, 16}}) {
    SCOPED_TRACE(c.layout);
    const TrialOutput out = RunTrialOf(Hull(c.layout));
    ASSERT_EQ(out.rows.size(), 2u);
    const TrialRow& con = RowOf(out, Mode::kConstraint);
    const TrialRow& ref = RowOf(out, Mode::kReference);
    EXPECT_EQ(con.rank, c.constraint_rank);
    EXPECT_EQ(ref.rank, c.unknowns);
    EXPECT_LT(ref.theta_err, 1e-8) << ref.message;
    EXPECT_GT(ref.comp_percent, 99.9999);
    EXPECT_NEAR(ref.achievable_comp_percent, 100.0, 1e-4);
    EXPECT_NEAR(ref.after_nT_m, 0.0, 1e-6);
    EXPECT_GT(ref.before_nT_m, 1.0);  // there was interference to remove
    EXPECT_NEAR(con.comp_percent, con.achievable_comp_percent, 1e-6);  // lls reaches the projection
  }
}

// The axial pair's differences obey no symmetry or trace relation: its constraint rows
// fail and say so; its reference mode still calibrates.
TEST(HullRuns, AnAxialPairHasNoConstraintEquations) {
  const TrialOutput out = RunTrialOf(Hull("axial"));
  const TrialRow& con = RowOf(out, Mode::kConstraint);
  EXPECT_EQ(con.status, SolveStatus::kFailed);
  EXPECT_TRUE(Contains(con.message, "no equations")) << con.message;
  EXPECT_TRUE(std::isnan(con.comp_percent));
  const TrialRow& ref = RowOf(out, Mode::kReference);
  EXPECT_EQ(ref.rank, 12);
  EXPECT_GT(ref.comp_percent, 99.9999);
  EXPECT_TRUE(std::isnan(ref.after_true_nT_m));  // a line does not see the whole tensor
}

// Compensated with the hull's true coefficients the readings' differences are the clean
// fields' (seed eq. 14 per baseline, exact for the hull), so the window fit finds the
// target where it is; uncompensated, the interference moves it.
TEST(HullRuns, PerfectCompensationLocatesTheTargetExactly) {
  const std::string text = Hull("cube", "[trajectory]",
                                "[[target]]\nposition_m = [0.0, 0.0, 15.0]\nmoment_Am2 = [20000.0, 10000.0, 50000.0]\n"
                                "[trajectory]");
  const ExperimentConfig cfg = ParseHull(text);
  const HullTrial trial(cfg, DeriveSeed({cfg.seed, 0, 0}));
  ASSERT_TRUE(trial.Locates());
  for (const ArraySample& s : trial.test()) {
    const std::vector<Vec3> b = CompensateArrayReadings(s.b_nT, trial.theta_true());
    EXPECT_LT((trial.geometry().Differences(b) - trial.geometry().Differences(s.clean_nT)).cwiseAbs().maxCoeff(),
              1e-8);
  }
  EXPECT_LT(trial.LocalisationAfter_m(trial.theta_true()), 1e-3);
  EXPECT_GT(trial.LocalisationBefore_m(), 0.1);
  EXPECT_EQ(trial.LocalisationCrlb_m(), 0.0);  // noise-free
  // The trial's rows: the same data; the reference mode's estimate (its reference tensor
  // now carries the target's curvature over the cube) locates within a fraction of the
  // uncompensated error.
  const TrialOutput out = RunTrialOf(text);
  const TrialRow& ref = RowOf(out, Mode::kReference);
  EXPECT_DOUBLE_EQ(ref.loc_before_m, trial.LocalisationBefore_m());
  EXPECT_LT(ref.loc_after_m, 0.2 * ref.loc_before_m);
}

// The model error's bias: none in the reference mode of four sensors spanning three
// dimensions (the difference algorithm then reproduces every difference, so G_ref r_i is
// the clean difference exactly); a cube's least-squares tensor leaves the target's
// curvature over the baselines, a bias that noise does not average away.
TEST(HullRuns, TheReferenceModesBiasIsTheFiniteBaselines) {
  const std::string target =
      "[[target]]\nposition_m = [0.0, 0.0, 15.0]\nmoment_Am2 = [20000.0, 10000.0, 50000.0]\n[trajectory]";
  const TrialRow tri = RowOf(RunTrialOf(Hull("trirectangular", "[trajectory]", target)), Mode::kReference);
  EXPECT_LT(tri.bias_theta, 1e-9);
  EXPECT_LT(tri.theta_err_identifiable, 1e-8);  // noise-free and unbiased: exact
  const TrialRow cube = RowOf(RunTrialOf(Hull("cube", "[trajectory]", target)), Mode::kReference);
  EXPECT_GT(cube.bias_theta, 1e-4);
  EXPECT_GT(cube.theta_err_identifiable, 1e-4);  // noise-free, and still not the truth
}

TEST(HullRuns, WhatAHullDoesNotTakeIsRefusedByName) {
  const auto refused = [](const std::string& text, const std::string& says) {
    try {
      ParseHull(text);
      ADD_FAILURE() << "accepted; expected: " << says;
    } catch (const InputError& e) {
      EXPECT_TRUE(Contains(e.what(), says)) << e.what();
    }
  };
  refused(Hull("cube", "[background]", "[vehicle]\npreset = \"lv2013\"\n[background]"), "[vehicle] does not apply");
  refused(Hull("cube", "names = [\"lls\"]", "names = [\"lls\"]\n[sensors]\nscale = [[1,1,1],[1,1,1],[1,1,1],[1,1,1]]"),
          "[sensors] does not apply");
  refused(Hull("cube", "[calibration]", "[calibration]\nmodel = \"coefficients\""), "calibration.model");
  refused(Hull("cube", "[calibration]", "[calibration]\nmodel_settings = { layout = \"cube\" }"),
          "calibration.model_settings");
  refused(Hull("cube", "mode = [\"constraint\", \"reference\"]", "mode = [\"scalar\"]"), "calibration.mode");
  refused(Hull("cube", "[estimators]", "[noise]\nbias_nT = [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]\n[estimators]"),
          "noise.bias_nT");
  refused(Hull("cube", "[estimators]", "[localisation]\nwindow = 1\n[estimators]"), "localisation.window");
  refused(Hull("cube", "position_m = [2.2, -0.3, 0.2]", "position_m = [0.7, -0.5, -0.4]"), "[[source]]");
  refused(Hull("cube", "layout = \"cube\"", "layout = \"dodecahedron\""), "layout");
  // A degenerate array: two coincident sensors.
  refused(Hull("cube", "layout = \"cube\"\nbaseline_m = 1.0", "positions_m = [[0,0,0],[1,0,0],[1,0,0],[0,0,1]]"),
          "[array]");
}

// The command line: a sweep over the presets runs (one point per layout, the N-sensor
// rows in the results), and simulate writes the hull's N-sensor recording that calibrate
// reads with the model's settings for that array.
TEST(HullRuns, RunSweepsTheLayoutsAndSimulateWritesTheArray) {
  TempDir dir;
  {
    std::ofstream f(dir.File("hull.toml"));
    f << Hull("cube", "[estimators]", "[sweep]\n\"array.layout\" = [\"cross\", \"cube\", \"axial\"]\n[estimators]");
  }
  const std::string cwd = dir.path().string();
  const test::CliResult run = RunCli(cwd, "run hull.toml --out run --quiet");
  ASSERT_EQ(run.status, 0) << run.err;
  std::ifstream trials(dir.File("run/trials.csv"));
  std::string header, line;
  std::getline(trials, header);
  int rows = 0;
  while (std::getline(trials, line)) ++rows;
  EXPECT_EQ(rows, 3 * 2);  // layouts x modes, one estimator

  std::string out;
  const test::CliResult sim = test::RunCliBoth(cwd, "simulate hull.toml --out cube.csv", &out);
  ASSERT_EQ(sim.status, 0) << sim.err;
  EXPECT_TRUE(Contains(out, "8 sensors, b1x..b8z")) << out;
  EXPECT_TRUE(Contains(out, "--set layout=cube")) << out;
  const test::CliResult cal = test::RunCliBoth(
      cwd,
      "calibrate cube.csv --model array-coefficients --set layout=cube --set mode=reference --estimator lls "
      "--out c.json",
      &out);
  ASSERT_EQ(cal.status, 0) << cal.err;
  EXPECT_TRUE(Contains(out + cal.err, "rank 84 of 84")) << out << cal.err;
  // The recording says which array it holds: another baseline or another array is refused.
  for (const auto& [sets, says] :
       {std::pair<std::string, std::string>{"--set layout=cube --set baseline_m=2", "is not the model's cube array"},
        {"--set layout=cross", "has 8 sensors, the model's cross array 4"}}) {
    const test::CliResult bad = test::RunCliBoth(
        cwd, "calibrate cube.csv --model array-coefficients " + sets + " --estimator lls --out bad.json", &out);
    EXPECT_EQ(bad.status, 2) << sets;
    EXPECT_TRUE(Contains(bad.err, says)) << bad.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("bad.json")));
}

}  // namespace
}  // namespace gradcomp
