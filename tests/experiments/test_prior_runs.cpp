// The "+prior" modes in the harness (issue 18, [prior]): a quiet-area calibration made
// before the permanent fields drifted, updated with the mission's data (the MAP of
// estimators/prior.hpp), against the truth of the vehicle before and after the drift.
#include <gtest/gtest.h>

#include <string>

#include "estimators/sensor_model.hpp"
#include "experiments/config/config.hpp"
#include "experiments/run/quiet_area_prior.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/tiny_experiment.hpp"
#include "model/compensation.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

// The seed's vehicle with fluxgate errors, no target (the constraint mode's assumptions
// hold exactly), noise-free.
constexpr const char* kMission = R"(
name = "prior"
seed = 11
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
offset_nT = [[10.0, -5.0, 3.0], [0.0, 8.0, -2.0], [-6.0, 1.0, 4.0], [2.0, 2.0, -9.0]]
[calibration]
mode = ["constraint", "integrated", "constraint+prior", "integrated+prior"]
samples = 60
test_samples = 30
bounds = "none"
[localisation]
enabled = false
[estimators]
names = ["lls"]
[prior]
samples = 60
)";

constexpr const char* kDrift =
    "hard_iron_drift_nT = [[40.0, -25.0, 18.0], [42.0, -24.0, 20.0], [39.0, -27.0, 18.0], [40.0, -24.0, 21.0]]\n";

std::string WithDrift() { return std::string(kMission) + kDrift; }

ExperimentConfig Parse(const std::string& text) { return ParseExperiment(toml::parse(text), "unit.toml"); }

// The vehicle before the drift, built from the preset and the drift written above.
Vehicle PreDriftVehicle(const ExperimentConfig& cfg) {
  Vehicle v = cfg.scenario.vehicle;
  const double d[4][3] = {{40, -25, 18}, {42, -24, 20}, {39, -27, 18}, {40, -24, 21}};
  for (int i = 0; i < 4; ++i) v.Bh_nT[static_cast<std::size_t>(i)] -= Vec3(d[i][0], d[i][1], d[i][2]);
  return v;
}

const TrialRow& RowOf(const TrialOutput& out, const std::string& mode) {
  for (const TrialRow& r : out.rows)
    if (ToString(r.mode) == mode) return r;
  throw std::runtime_error("no row of mode " + mode);
}

// Noise-free, the quiet-area calibration is the truth of the vehicle before the drift:
// the seed's eq. 14-17 coefficients of its K_i and B_i^h - drift (reference mode), and
// the sensors' models of that vehicle (integrated mode).
TEST(PriorRuns, ANoiseFreeQuietAreaPriorIsThePreDriftTruth) {
  const ExperimentConfig cfg = Parse(WithDrift());
  const Vehicle before = PreDriftVehicle(cfg);
  const GaussianPrior k = QuietAreaPrior(cfg, Mode::kConstraint, 5);
  const Theta truth = TrueCoefficients(before).ToTheta();
  EXPECT_EQ(k.model, "coefficients");
  EXPECT_LT((k.mean - truth).norm(), 1e-8 * truth.norm());
  // And not the mission's: the drift moved the coefficients by far more than that.
  EXPECT_GT((k.mean - TrueCoefficients(cfg.scenario.vehicle).ToTheta()).norm(), 1e-4 * truth.norm());
  EXPECT_EQ(k.covariance.rows(), 36);
  EXPECT_GT(k.covariance.trace(), 0.0);  // at 1 nT for noise-free data (PriorSigma_nT)
  EXPECT_DOUBLE_EQ(k.sigma_nT, 1.0);

  const GaussianPrior s = QuietAreaPrior(cfg, Mode::kIntegrated, 5);
  const Eigen::VectorXd sensors = SensorModel().TrueParameters(before);
  EXPECT_EQ(s.model, "sensors");
  EXPECT_LT((s.mean - sensors).norm(), 1e-6 * sensors.norm());
}

// Without a drift the prior is right, so the update recovers everything: the constraint
// mode alone sees 16 of 36, with the prior all 36, exactly.
TEST(PriorRuns, WithoutADriftTheUpdatedConstraintModeRecoversAll36) {
  const TrialOutput out = test::RunTrialOf(kMission);
  const TrialRow& alone = RowOf(out, "constraint");
  const TrialRow& updated = RowOf(out, "constraint+prior");
  EXPECT_EQ(alone.rank, 16);
  EXPECT_LT(alone.comp_percent, 90.0);
  EXPECT_EQ(updated.rank, 36);
  EXPECT_LT(updated.theta_err, 1e-8);
  EXPECT_GT(updated.comp_percent, 99.9999);
  const TrialRow& integrated = RowOf(out, "integrated+prior");
  EXPECT_EQ(integrated.rank, 45);
  EXPECT_LT(integrated.theta_err, 1e-7);
}

// After the drift the prior is wrong where the constraint mode cannot look: the update
// keeps some of the old hard iron there, so it falls short of exact but far above the
// mode alone; the integrated mode needs no prior, and a wrong one only biases it.
TEST(PriorRuns, AfterADriftTheUpdateKeepsTheOldHardIronWhereTheDataCannotSee) {
  const TrialOutput out = test::RunTrialOf(WithDrift());
  const TrialRow& alone = RowOf(out, "constraint");
  const TrialRow& updated = RowOf(out, "constraint+prior");
  EXPECT_GT(updated.comp_percent, alone.achievable_comp_percent + 20.0);
  EXPECT_LT(updated.comp_percent, 99.99);
  EXPECT_GT(updated.theta_err, 1e-5);
  const TrialRow& integrated = RowOf(out, "integrated");
  const TrialRow& integrated_prior = RowOf(out, "integrated+prior");
  EXPECT_LT(integrated.theta_err, 1e-7);
  EXPECT_GT(integrated_prior.theta_err, 1e-6);
}

TEST(PriorRuns, BadPriorTablesNameWhatIsWrong) {
  const auto message = [](const std::string& text) {
    try {
      BuildEstimatorSpecs(Parse(text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string no_table = kMission;
  no_table.erase(no_table.find("[prior]"));
  EXPECT_TRUE(test::Contains(message(no_table), "add a [prior] table")) << message(no_table);
  std::string no_mode = kMission;
  no_mode.replace(no_mode.find("\"constraint+prior\", \"integrated+prior\""), 38, "\"reference\"");
  EXPECT_TRUE(test::Contains(message(no_mode), "calibration.mode has none")) << message(no_mode);
  const std::string short_drift = std::string(kMission) + "hard_iron_drift_nT = [[1.0, 2.0, 3.0]]\n";
  EXPECT_TRUE(test::Contains(message(short_drift), "hard_iron_drift_nT")) << message(short_drift);
  const std::string bad_estimator = std::string(kMission) + "estimator = \"lsq\"\n";
  EXPECT_TRUE(test::Contains(message(bad_estimator), "prior.estimator")) << message(bad_estimator);
  std::string bad_mode = kMission;
  bad_mode.replace(bad_mode.find("\"constraint+prior\""), 18, "\"constraint+priors\"");
  EXPECT_TRUE(test::Contains(message(bad_mode), "+prior")) << message(bad_mode);
}

}  // namespace
}  // namespace gradcomp
