// [sensors] in the harness (issue 18): the fluxgates' own errors in the simulator, and
// the seed's coefficients absorbing them where model/sensor_errors.hpp says they do.
#include <gtest/gtest.h>

#include <string>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

constexpr const char* kSensorErrors = R"(
name = "sensors"
seed = 3
[array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
[trajectory]
kind = "random_attitude"
spread_m = 3.0
[sensors]
scale = [[0.002, -0.001, 0.003], [-0.004, 0.001, 0.002], [0.001, 0.003, -0.002], [0.0, -0.002, 0.001]]
nonorthogonality_deg = [[0.1, -0.2, 0.05], [0.3, 0.1, -0.1], [-0.2, 0.0, 0.2], [0.1, 0.1, 0.1]]
misalignment_deg = [[0.2, 0.0, -0.3], [0.0, 0.4, 0.1], [-0.5, 0.2, 0.0], [0.1, -0.1, 0.3]]
offset_nT = [[10.0, -5.0, 3.0], [0.0, 8.0, -2.0], [-6.0, 1.0, 4.0], [2.0, 2.0, -9.0]]
[calibration]
mode = ["reference"]
samples = 40
test_samples = 20
bounds = "none"
[localisation]
enabled = false
[estimators]
names = ["lls"]
)";

TrialRow RunOne(const std::string& text) { return test::RunTrialOf(text).rows.at(0); }

// No target: the errors act on uniform fields only and the coefficients absorb them:
// lls finds the effective coefficients and compensates everything.
TEST(SensorErrorRuns, AbsorbedInAUniformField) {
  const TrialRow r = RunOne(kSensorErrors);
  EXPECT_LT(r.theta_err, 1e-8);
  EXPECT_GT(r.comp_percent, 99.9999);
}

// A target near the array: the residual (M_i - I) dB_i of its differences stays.
TEST(SensorErrorRuns, TheTargetsDifferencesStayDistorted) {
  std::string text = kSensorErrors;
  text.replace(text.find("[sensors]"), 9,
               "[[target]]\nposition_m = [0.0, 0.0, 8.0]\nmoment_Am2 = [20000.0, 10000.0, 50000.0]\n[sensors]");
  const TrialRow r = RunOne(text);
  EXPECT_LT(r.comp_percent, 99.99);
  EXPECT_GT(r.comp_percent, 90.0);
  // Without the errors the same scenario compensates exactly.
  text.erase(text.find("[sensors]"), text.find("[calibration]") - text.find("[sensors]"));
  EXPECT_GT(RunOne(text).comp_percent, 99.9999);
}

// The scalar mode (model `sensors`) in the harness, from the background's intensity
// (no scalar magnetometer): in a uniform field it finds the sensors and the coefficients
// they imply exactly, with neither a reference tensor nor the seed's constraints.
TEST(SensorErrorRuns, TheScalarModeCalibratesWithoutAReference) {
  std::string text = kSensorErrors;
  const std::string reference_mode = "mode = [\"reference\"]", calibration_samples = "samples = 40";
  text.replace(text.find(reference_mode), reference_mode.size(), "mode = [\"scalar\"]");
  text.replace(text.find(calibration_samples), calibration_samples.size(), "samples = 100");
  const TrialRow r = RunOne(text);
  EXPECT_EQ(r.mode.mode, Mode::kScalar);
  EXPECT_EQ(r.rank, 45);
  EXPECT_LT(r.theta_err, 1e-6);
  EXPECT_GT(r.comp_percent, 99.9999);
  // A target near the array changes |B| and the field across it: the mode is biased
  // (the assumption of one known magnitude fails), though it still removes most of the
  // interference.
  text.replace(text.find("[sensors]"), 9,
               "[[target]]\nposition_m = [0.0, 0.0, 15.0]\nmoment_Am2 = [20000.0, 10000.0, 50000.0]\n[sensors]");
  const TrialRow near = RunOne(text);
  EXPECT_GT(near.theta_err, 1e-4);
  EXPECT_LT(near.comp_percent, 99.99);
  EXPECT_GT(near.comp_percent, 50.0);
}

// The integrated mode (the magnitudes with the seed's eq. 19-20 on the corrected
// fields) in the harness, from the background's intensity: in a uniform field it finds
// the coefficients exactly as the scalar mode does.
TEST(SensorErrorRuns, TheIntegratedModeCalibratesWithoutAReference) {
  std::string text = kSensorErrors;
  const std::string reference_mode = "mode = [\"reference\"]", calibration_samples = "samples = 40";
  text.replace(text.find(reference_mode), reference_mode.size(), "mode = [\"integrated\"]");
  text.replace(text.find(calibration_samples), calibration_samples.size(), "samples = 100");
  const TrialRow r = RunOne(text);
  EXPECT_EQ(r.mode.mode, Mode::kIntegrated);
  EXPECT_EQ(r.rank, 45);
  EXPECT_LT(r.theta_err, 1e-6);
  EXPECT_GT(r.comp_percent, 99.9999);
}

TEST(SensorErrorRuns, ImpossibleErrorsAreRefused) {
  std::string text = kSensorErrors;
  text.replace(text.find("[0.002, -0.001, 0.003]"), 22, "[0.7, -0.001, 0.003]");
  const std::string msg = test::InputErrorMessage([&] { ParseExperiment(toml::parse(text), "u.toml"); });
  EXPECT_TRUE(test::Contains(msg, "sensor 1")) << msg;
  EXPECT_TRUE(test::Contains(msg, "scale")) << msg;
}

}  // namespace
}  // namespace gradcomp
