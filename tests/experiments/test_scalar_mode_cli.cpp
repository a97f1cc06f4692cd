// calibrate, analyze and compensate in the scalar mode (issue 18) as a user runs them:
// a recording of the seed's vehicle with fluxgate errors in a uniform field (no
// target), calibrated from the quiet area's intensity alone; the coefficients file's
// sensor models; compensation against gref; and the refusals.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "experiments/config/config.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

constexpr const char* kScenario = R"(
name = "scalar-cli"
seed = 5
[array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
[background]
intensity_nT = 50000.0
[trajectory]
kind = "random_attitude"
spread_m = 3.0
[sensors]
scale = [[0.002, -0.001, 0.003], [-0.004, 0.001, 0.002], [0.001, 0.003, -0.002], [0.0, -0.002, 0.001]]
nonorthogonality_deg = [[0.1, -0.2, 0.05], [0.3, 0.1, -0.1], [-0.2, 0.0, 0.2], [0.1, 0.1, 0.1]]
misalignment_deg = [[0.2, 0.0, -0.3], [0.0, 0.4, 0.1], [-0.5, 0.2, 0.0], [0.1, -0.1, 0.3]]
offset_nT = [[10.0, -5.0, 3.0], [0.0, 8.0, -2.0], [-6.0, 1.0, 4.0], [2.0, 2.0, -9.0]]
)";

class ScalarModeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    test::WriteFile(dir.File("s.toml"), kScenario);
    ASSERT_EQ(RunCli(Cwd(), "simulate s.toml --out rec.csv --samples 150").status, 0);
  }
  std::string Cwd() const { return dir.path().string(); }
  test::TempDir dir;
};

TEST_F(ScalarModeCli, CalibratesFromTheIntensityAndCompensates) {
  ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode scalar --intensity-nT 50000 --estimator lls "
                          "--out c.json")
                .status,
            0);
  const nlohmann::json j = nlohmann::json::parse(test::ReadFile(dir.File("c.json")));
  EXPECT_EQ(j["model"], "sensors");
  EXPECT_EQ(j["mode"], "scalar");
  EXPECT_EQ(j["rank"], 45);
  ASSERT_EQ(j["sensors"].size(), 4u);
  // The coefficients the file holds are the vehicle's effective ones (TrueCoefficients,
  // which absorb the sensor errors), found without a reference tensor.
  const ExperimentConfig cfg = LoadExperiment(dir.File("s.toml"));
  const CoefficientsFile c = ReadCoefficients(dir.File("c.json"));
  const Theta truth = TrueCoefficients(cfg.scenario.vehicle).ToTheta();
  EXPECT_LT((c.coefficients.ToTheta() - truth).cwiseAbs().maxCoeff(), 1e-6);
  // Sensor 1's matrix is the gauge: upper triangular.
  EXPECT_EQ(j["sensors"][0]["matrix"][1][0], 0.0);
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs c.json --out comp.csv").status, 0);
  // analyze: every parameter identifiable from this attitude sweep.
  std::string out;
  ASSERT_EQ(RunCli(Cwd(), "analyze rec.csv --array s.toml --mode scalar --intensity-nT 50000 --json", &out).status,
            0);
  EXPECT_EQ(nlohmann::json::parse(out)["rank"], 45);
}

TEST_F(ScalarModeCli, RefusesWhatItCannotUse) {
  // No f_nT and no intensity: what is missing, exit 2, nothing written.
  test::CliResult r = RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode scalar --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "needs the field's magnitude")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("c.json")));
  r = RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode constraint --intensity-nT 50000 --estimator lls --out "
                    "c.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "takes no field magnitude")) << r.err;
  r = RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode scalar --intensity-nT 48 --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "intensity_nT must be the field's magnitude in nT")) << r.err;
  r = RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode scalar --model physical --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "does not support mode 'scalar'")) << r.err;
}

}  // namespace
}  // namespace gradcomp
