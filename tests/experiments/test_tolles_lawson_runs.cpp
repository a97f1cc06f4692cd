// Tolles-Lawson in the harness (issue 17): the simulator's scalar magnetometer swept
// like the other models, and a real recording as the data of every trial
// ([recording]), with the scalar metrics of run/scalar_evaluation.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include "cli_support.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::TempDir;

// The seed's vehicle with a scalar magnetometer: permanent and induced terms only
// (no derivatives, so the model's design on any segment equals the simulator's), no
// target (|B_1| constant: the band-pass removes it), MagNav.jl's band.
constexpr const char* kTlExperiment = R"(
name = "tl"
seed = 21
[array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
[trajectory]
kind = "smooth"
period_s = 4.0
roll_amplitude_deg = 15.0
yaw_amplitude_deg = 15.0
[scalar_magnetometer]
terms = "permanent,induced5"
coefficients_nT = [12.0, -8.0, 5.0, 40.0, -15.0, 10.0, 30.0, -20.0]
sigma_nT = SIGMA
[calibration]
model = "tolles-lawson"
samples = 300
test_samples = 100
[calibration.model_settings]
terms = "permanent,induced5"
[estimators]
names = ["lls", "ceres"]
)";

std::string WithSigma(double sigma) {
  std::string s = kTlExperiment;
  s.replace(s.find("SIGMA"), 5, std::to_string(sigma));
  return s;
}

using test::RunTrialOf;

// Noise-free, the model is the simulator's: every estimator recovers the coefficients
// and removes the interference, in the band and outside it.
TEST(TollesLawsonRuns, RecoversTheSimulatedCoefficients) {
  const TrialOutput out = RunTrialOf(WithSigma(0.0));
  ASSERT_EQ(out.rows.size(), 2u);
  for (const TrialRow& r : out.rows) {
    EXPECT_EQ(r.rank, 8) << r.estimator;
    EXPECT_LT(r.theta_err, 1e-6) << r.estimator;
    EXPECT_GT(r.comp_percent, 99.9999) << r.estimator;
    EXPECT_GT(r.f_before_nT, 1.0) << r.estimator;
    EXPECT_LT(r.f_after_nT, 1e-6 * r.f_before_nT) << r.estimator;
    EXPECT_LT(r.f_after_band_nT, 1e-6 * r.f_before_band_nT) << r.estimator;
    EXPECT_GT(r.condition_number, 1.0);
    EXPECT_TRUE(std::isnan(r.crlb_theta)) << "no bound for a band-passed fit";
    EXPECT_TRUE(std::isnan(r.loc_before_m)) << "no localisation for a scalar model";
  }
}

// With white noise on f only the noise is left after compensation: the unfiltered std
// of the test rows' f - fref - A p is sigma (plus the small estimation error), in the
// band the band's share of it.
TEST(TollesLawsonRuns, OnlyTheNoiseIsLeft) {
  const TrialOutput out = RunTrialOf(WithSigma(1.0));
  const TrialRow& r = out.rows[0];
  ASSERT_EQ(r.estimator, "lls");
  EXPECT_NEAR(r.f_after_nT, 1.0, 0.15);  // 100 test rows: the sample std within ~7 %
  EXPECT_LT(r.f_after_band_nT, r.f_after_nT);
  EXPECT_GT(r.f_before_nT, 5.0);
  EXPECT_GT(r.comp_percent, 80.0);
}

// Unfiltered (band_hz=none), the fit carries the earth's field: the metrics are still
// those of the interference, and the data say what the induced diagonal absorbs.
TEST(TollesLawsonRuns, UnfilteredModelHasNoBand) {
  std::string text = WithSigma(0.1);
  text.replace(text.find("terms = \"permanent,induced5\"\n[estimators]"), 28,
               "terms = \"permanent,induced5\"\nband_hz = \"none\"\n");
  const TrialOutput out = RunTrialOf(text);
  const TrialRow& r = out.rows[0];
  EXPECT_TRUE(std::isnan(r.f_after_band_nT));
  EXPECT_TRUE(std::isnan(r.f_before_band_nT));
  EXPECT_TRUE(std::isfinite(r.f_after_nT));
}

// A model of a scalar magnetometer needs one; it has no modes.
TEST(TollesLawsonRuns, ExperimentErrorsNameWhatIsMissing) {
  std::string no_scalar = WithSigma(0.0);
  no_scalar.erase(no_scalar.find("[scalar_magnetometer]"), no_scalar.find("[calibration]") - no_scalar.find("[scalar_magnetometer]"));
  std::string msg = test::InputErrorMessage([&] { ParseExperiment(toml::parse(no_scalar), "u.toml"); });
  EXPECT_TRUE(Contains(msg, "[scalar_magnetometer]")) << msg;
  std::string with_mode = WithSigma(0.0);
  with_mode.replace(with_mode.find("[calibration]\n"), 14, "[calibration]\nmode = [\"reference\"]\n");
  msg = test::InputErrorMessage([&] { ParseExperiment(toml::parse(with_mode), "u.toml"); });
  EXPECT_TRUE(Contains(msg, "calibration.mode")) << msg;
  std::string bad_coefficients = WithSigma(0.0);
  bad_coefficients.replace(bad_coefficients.find("coefficients_nT = ["), 19, "coefficients_nT = [1.0, ");
  msg = test::InputErrorMessage([&] { ParseExperiment(toml::parse(bad_coefficients), "u.toml"); });
  EXPECT_TRUE(Contains(msg, "8 coefficients")) << msg;
  std::string bad_setting = WithSigma(0.0);
  bad_setting.insert(bad_setting.find("[estimators]"), "band_Hz = \"none\"\n");
  msg = test::InputErrorMessage([&] { ParseExperiment(toml::parse(bad_setting), "u.toml"); });
  EXPECT_TRUE(Contains(msg, "band_Hz")) << msg;
}

// MagNav.jl's real segment as the data of a run: the lls row of the harness is what
// calibrate on the first 700 rows and compensate of the whole segment give, scored on
// rows 701-1000 here from compensate's output.
TEST(TollesLawsonRuns, RecordingSourceScoresTheHeldOutRows) {
  TempDir dir;
  const std::string mat = test::MagNavData("test_data_TL.mat");
  test::WriteFile(dir.File("m.toml"), "name = \"m\"\n[recording]\nfile = \"" + mat +
                                          "\"\nmap = \"magnav-tl\"\ntrain_fraction = 0.7\n[calibration]\nmodel = "
                                          "\"tolles-lawson\"\n[estimators]\nnames = [\"lls\"]\n");
  const ExperimentConfig cfg = LoadExperiment(dir.File("m.toml"));
  EXPECT_EQ(cfg.calibration.samples, 700);
  EXPECT_EQ(cfg.calibration.test_samples, 300);
  SweepPoint pt;
  pt.config = cfg;
  const TrialOutput out = RunTrial(pt, 0, BuildEstimatorSpecs(cfg), 0);
  ASSERT_EQ(out.rows.size(), 1u);
  const TrialRow& r = out.rows[0];
  ASSERT_TRUE(r.usable()) << r.message;
  EXPECT_TRUE(std::isnan(r.comp_percent)) << "no truth in a real recording";

  const std::string d = dir.path().string();
  ASSERT_EQ(RunCli(d, "import " + mat + " --map magnav-tl --out tl.csv").status, 0);
  ASSERT_EQ(RunCli(d, "calibrate tl.csv --model tolles-lawson --estimator lls --samples 700 --out c.json").status, 0);
  ASSERT_EQ(RunCli(d, "compensate tl.csv --coeffs c.json --out out.csv").status, 0);
  // The std of f and of f_c_nT over rows 701..1000 (the compensated segment's
  // derivatives at row 701 differ from the test slice's one-sided ones: eddy terms).
  std::istringstream in(test::ReadFile(dir.File("out.csv")));
  std::string line;
  std::vector<std::string> head;
  int fcol = -1, ccol = -1;
  std::vector<double> f, fc;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (fcol < 0) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (cells[i] == "f_nT") fcol = static_cast<int>(i);
        if (cells[i] == "f_c_nT") ccol = static_cast<int>(i);
      }
      ASSERT_GE(fcol, 0);
      ASSERT_GE(ccol, 0);
      continue;
    }
    f.push_back(std::stod(cells[static_cast<std::size_t>(fcol)]));
    fc.push_back(std::stod(cells[static_cast<std::size_t>(ccol)]));
  }
  ASSERT_EQ(f.size(), 1000u);
  const auto stddev = [](const std::vector<double>& v, std::size_t from) {
    double m = 0, ss = 0;
    const double n = static_cast<double>(v.size() - from);
    for (std::size_t i = from; i < v.size(); ++i) m += v[i];
    m /= n;
    for (std::size_t i = from; i < v.size(); ++i) ss += (v[i] - m) * (v[i] - m);
    return std::sqrt(ss / (n - 1));
  };
  EXPECT_NEAR(r.f_before_nT, stddev(f, 700), 1e-9);
  EXPECT_NEAR(r.f_after_nT, stddev(fc, 700), 2e-3 * r.f_after_nT);
  EXPECT_LT(r.f_after_nT, r.f_before_nT);  // measured 1.50 against 1.65 nT
}

// [recording] is for scalar models; the simulator's tables do not apply to it; its
// rows are split by train_fraction, not by calibration.samples.
TEST(TollesLawsonRuns, RecordingSourceRefusesWhatDoesNotApply) {
  TempDir dir;
  const std::string head = "name = \"m\"\n[recording]\nfile = \"" + test::MagNavData("test_data_TL.mat") +
                           "\"\nmap = \"magnav-tl\"\n";
  const auto message = [&](const std::string& rest) {
    test::WriteFile(dir.File("m.toml"), head + rest);
    return test::InputErrorMessage([&] { LoadExperiment(dir.File("m.toml")); });
  };
  std::string msg = message("[estimators]\nnames = [\"lls\"]\n");
  EXPECT_TRUE(Contains(msg, "tolles-lawson")) << msg;
  msg = message("[trajectory]\nkind = \"smooth\"\n[calibration]\nmodel = \"tolles-lawson\"\n");
  EXPECT_TRUE(Contains(msg, "[trajectory] does not apply")) << msg;
  msg = message("[calibration]\nmodel = \"tolles-lawson\"\nsamples = 100\n");
  EXPECT_TRUE(Contains(msg, "train_fraction")) << msg;
  msg = message("train_fraction = 1.0\n[calibration]\nmodel = \"tolles-lawson\"\n");
  EXPECT_TRUE(Contains(msg, "recording.train_fraction")) << msg;
  test::WriteFile(dir.File("m.toml"), "[recording]\nfile = \"nope.mat\"\n[calibration]\nmodel = \"tolles-lawson\"\n");
  msg = test::InputErrorMessage([&] { LoadExperiment(dir.File("m.toml")); });
  EXPECT_TRUE(Contains(msg, "nope.mat")) << msg;
}

}  // namespace
}  // namespace gradcomp
