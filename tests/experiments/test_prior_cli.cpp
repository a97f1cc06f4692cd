// calibrate --prior and analyze --prior (issue 18): a quiet-area reference calibration
// completes the constraint mode's calibration (rank 36 with the prior, 16 alone), the
// posterior's uncertainty is written, and a prior from another array, another model,
// without covariance or without a noise sigma is refused with exit status 2 naming the
// file and key.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::RunCliBoth;

class PriorCli : public ::testing::Test {
 protected:
  void SetUp() override {
    cwd_ = dir_.path().string();
    lv_ = test::Quote(test::kSourceDir + "/experiments/lv2013.toml");
    ASSERT_EQ(RunCli(cwd_, "simulate " + lv_ + " --samples 120 --out rec.csv").status, 0);
    ASSERT_EQ(RunCli(cwd_, "calibrate rec.csv --array " + lv_ +
                               " --mode reference --estimator lls --samples 60 --sigma 1 --out prior.json")
                  .status,
              0);
  }
  std::string Calibrate(const std::string& extra) const {
    return "calibrate rec.csv --array " + lv_ + " --mode constraint --estimator lls --first 60 " + extra;
  }
  test::TempDir dir_;
  std::string cwd_, lv_;
};

TEST_F(PriorCli, CalibrateWithAReferencePriorHasFullRankAndThePosteriorsUncertainty) {
  std::string out;
  ASSERT_EQ(RunCli(cwd_, Calibrate("--prior prior.json --out map.json"), &out).status, 0);
  EXPECT_TRUE(Contains(out, "rank 36 of 36 with the prior (data alone 16")) << out;
  const CoefficientsFile map = ReadCoefficients(dir_.File("map.json"));
  const CoefficientsFile prior = ReadCoefficients(dir_.File("prior.json"));
  EXPECT_EQ(map.rank, 36);
  EXPECT_EQ(map.prior_source, "prior.json");
  EXPECT_EQ(map.prior_rank, 36);
  EXPECT_EQ(map.sigma_nT, 1.0);  // the prior's sigma, none given
  ASSERT_TRUE(map.has_uncertainty);
  // The posterior is no wider than the prior in any parameter (more information).
  for (int i = 0; i < kNumTheta; ++i) EXPECT_LE(map.covariance(i, i), prior.covariance(i, i) * (1 + 1e-9)) << i;
  // The posterior can be the next calibration's prior.
  ASSERT_EQ(RunCli(cwd_, Calibrate("--prior map.json --out map2.json")).status, 0);
  // analyze: the rank with the prior and the data's alone.
  ASSERT_EQ(RunCli(cwd_, "analyze rec.csv --array " + lv_ + " --mode constraint --first 60 --prior prior.json --json",
                   &out)
                .status,
            0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["rank"].get<int>(), 36);
  EXPECT_EQ(j["prior"]["data_rank"].get<int>(), 16);
  EXPECT_EQ(j["prior"]["rank"].get<int>(), 36);
}

TEST(PriorScalarCli, TheScalarModesSensorModelTakesItsOwnPosteriorAsAPrior) {
  // The sensors model (45 parameters) writes its parameters' covariance; a later
  // calibration takes it as a prior and records the posterior's.
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("s.toml"), R"(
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
offset_nT = [[10.0, -5.0, 3.0], [0.0, 8.0, -2.0], [-6.0, 1.0, 4.0], [2.0, 2.0, -9.0]]
)");
  ASSERT_EQ(RunCli(cwd, "simulate s.toml --out rec.csv --samples 300").status, 0);
  const std::string base = "calibrate rec.csv --array s.toml --mode scalar --intensity-nT 50000 --estimator lls ";
  ASSERT_EQ(RunCli(cwd, base + "--samples 150 --sigma 1 --out first.json").status, 0);
  const CoefficientsFile first = ReadCoefficients(dir.File("first.json"));
  ASSERT_EQ(first.parameter_covariance.rows(), 45);
  std::string out;
  ASSERT_EQ(RunCli(cwd, base + "--first 150 --prior first.json --out second.json", &out).status, 0);
  EXPECT_TRUE(Contains(out, "rank 45 of 45 with the prior")) << out;
  const CoefficientsFile second = ReadCoefficients(dir.File("second.json"));
  EXPECT_EQ(second.prior_source, "first.json");
  ASSERT_EQ(second.parameter_covariance.rows(), 45);
  // Twice the information (the same number of rows again): the posterior's variances
  // are smaller than the prior's.
  for (int i = 0; i < 45; ++i) EXPECT_LT(second.parameter_covariance(i, i), first.parameter_covariance(i, i)) << i;
  ASSERT_EQ(RunCli(cwd, "analyze rec.csv --array s.toml --mode scalar --intensity-nT 50000 --first 150 --prior "
                        "first.json --json",
                   &out)
                .status,
            0);
  EXPECT_EQ(nlohmann::json::parse(out)["prior"]["rank"].get<int>(), 45);
}

TEST_F(PriorCli, BadPriorsExitTwoNamingTheFileAndKey) {
  auto refused = [&](const std::string& args, const std::vector<std::string>& says) {
    std::string out;
    const test::CliResult r = RunCliBoth(cwd_, args, &out);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    for (const auto& s : says) EXPECT_TRUE(Contains(r.err, s)) << args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir_.File("bad.json"))) << args;
  };
  // Another array.
  test::WriteFile(dir_.File("wide.toml"), "[array]\nlayout = \"trirectangular\"\nbaseline_m = 2.0\n");
  refused("calibrate rec.csv --array wide.toml --mode constraint --estimator lls --prior prior.json --out bad.json",
          {"--prior prior.json", "array"});
  // Another model.
  ASSERT_EQ(RunCli(cwd_, "calibrate rec.csv --array " + lv_ +
                             " --mode reference --model physical --estimator lls --samples 60 --sigma 1 --out phys.json")
                .status,
            0);
  refused(Calibrate("--prior phys.json --out bad.json"), {"phys.json", "key \"model\"", "physical"});
  // Without covariance: the uncertainty removed.
  auto j = nlohmann::json::parse(test::ReadFile(dir_.File("prior.json")));
  j.erase("uncertainty");
  test::WriteFile(dir_.File("nocov.json"), j.dump(2));
  refused(Calibrate("--prior nocov.json --out bad.json"), {"nocov.json", "key \"uncertainty\"", "theta_covariance"});
  refused("analyze rec.csv --array " + lv_ + " --mode constraint --prior nocov.json",
          {"nocov.json", "key \"uncertainty\""});
  // A covariance of the wrong shape.
  j = nlohmann::json::parse(test::ReadFile(dir_.File("prior.json")));
  j["uncertainty"]["theta_covariance"].erase(0);
  test::WriteFile(dir_.File("short.json"), j.dump(2));
  refused(Calibrate("--prior short.json --out bad.json"), {"short.json", "theta_covariance", "36 rows"});
  // A prior whose sigma is zero, and no --sigma: nothing weighs it.
  j = nlohmann::json::parse(test::ReadFile(dir_.File("prior.json")));
  j["uncertainty"]["sigma_nT"] = 0.0;
  test::WriteFile(dir_.File("nosigma.json"), j.dump(2));
  refused(Calibrate("--prior nosigma.json --out bad.json"), {"nosigma.json", "uncertainty.sigma_nT", "--sigma"});
  // Missing file.
  refused(Calibrate("--prior missing.json --out bad.json"), {"missing.json"});
}

}  // namespace
}  // namespace gradcomp
