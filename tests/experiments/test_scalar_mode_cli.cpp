// calibrate, analyze and compensate in the scalar mode (issue 18) as a user runs them:
// a recording of the seed's vehicle with fluxgate errors in a uniform field (no
// target), calibrated from the quiet area's intensity alone; the coefficients file's
// sensor models; compensation against gref; and the refusals.
#include <gtest/gtest.h>

#include <fmt/format.h>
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
  // The mode fits field magnitudes: its objective is in nT^2, not (nT/m)^2.
  ASSERT_EQ(RunCli(Cwd(), "analyze rec.csv --array s.toml --mode scalar --intensity-nT 50000", &out).status, 0);
  EXPECT_TRUE(Contains(out, " nT^2)\n")) << out;
  EXPECT_FALSE(Contains(out, "(nT/m)^2")) << out;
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


// The integrated mode (the magnitudes and the seed's eq. 19-20 on the corrected fields)
// from the same commands: the same effective coefficients, every parameter identifiable.
TEST_F(ScalarModeCli, IntegratedModeCalibratesAndAnalyzes) {
  ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode integrated --intensity-nT 50000 --estimator lls "
                          "--out c.json")
                .status,
            0);
  const nlohmann::json j = nlohmann::json::parse(test::ReadFile(dir.File("c.json")));
  EXPECT_EQ(j["model"], "sensors");
  EXPECT_EQ(j["mode"], "integrated");
  EXPECT_EQ(j["rank"], 45);
  // (To the precision of the model's dense statistics: F(0) ~ 1e11 nT^2 resolves ~1e-5.)
  const ExperimentConfig cfg = LoadExperiment(dir.File("s.toml"));
  const Theta truth = TrueCoefficients(cfg.scenario.vehicle).ToTheta();
  EXPECT_LT((ReadCoefficients(dir.File("c.json")).coefficients.ToTheta() - truth).cwiseAbs().maxCoeff(), 1e-4);
  std::string out;
  ASSERT_EQ(
      RunCli(Cwd(), "analyze rec.csv --array s.toml --mode integrated --intensity-nT 50000 --json", &out).status, 0);
  EXPECT_EQ(nlohmann::json::parse(out)["rank"], 45);
  // Without any magnitude: the message names every way to give one.
  const test::CliResult r =
      RunCli(Cwd(), "calibrate rec.csv --array s.toml --mode integrated --estimator lls --out d.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "f1_nT..f4_nT")) << r.err;
  EXPECT_TRUE(Contains(r.err, "--intensity-nT")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("d.json")));
}

// rec.csv with extra columns: `names` in the header, `values` on every data row.
std::string WithColumns(const std::string& csv, const std::string& names, const std::string& values) {
  std::string out;
  std::size_t pos = 0;
  bool header = true;
  while (pos < csv.size()) {
    std::size_t end = csv.find('\n', pos);
    if (end == std::string::npos) end = csv.size();
    const std::string line = csv.substr(pos, end - pos);
    pos = end + 1;
    if (line.empty() || line[0] == '#') {
      out += line + "\n";
      continue;
    }
    out += fmt::format("{},{}\n", line, header ? names : values);
    header = false;
  }
  return out;
}

// f1_nT..f4_nT (the magnitude at each sensor; here the uniform field's) are read from CSV
// and HDF5 in place of --intensity-nT; an incomplete group and a bad value are refused.
TEST_F(ScalarModeCli, ReadsPerSensorMagnitudes) {
  const std::string csv = test::ReadFile(dir.File("rec.csv"));
  test::WriteFile(dir.File("f.csv"), WithColumns(csv, "f1_nT,f2_nT,f3_nT,f4_nT", "50000,50000,50000,50000"));
  ASSERT_EQ(RunCli(Cwd(), "import f.csv --out f.h5").status, 0);
  const ExperimentConfig cfg = LoadExperiment(dir.File("s.toml"));
  const Theta truth = TrueCoefficients(cfg.scenario.vehicle).ToTheta();
  for (const char* file : {"f.csv", "f.h5"})
    for (const char* mode : {"integrated", "scalar"}) {
      const std::string out = fmt::format("c_{}_{}.json", mode, file[2]);
      ASSERT_EQ(RunCli(Cwd(), fmt::format("calibrate {} --array s.toml --mode {} --estimator lls --out {}", file,
                                          mode, out))
                    .status,
                0)
          << file << " " << mode;
      EXPECT_LT((ReadCoefficients(dir.File(out)).coefficients.ToTheta() - truth).cwiseAbs().maxCoeff(), 1e-4)
          << file << " " << mode;
    }
  test::WriteFile(dir.File("g.csv"), WithColumns(csv, "f1_nT,f2_nT", "50000,50000"));
  test::CliResult r = RunCli(Cwd(), "calibrate g.csv --array s.toml --mode integrated --estimator lls --out g.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "missing f3_nT, f4_nT")) << r.err;
  test::WriteFile(dir.File("h.csv"), WithColumns(csv, "f1_nT,f2_nT,f3_nT,f4_nT", "50000,50000,-1,50000"));
  r = RunCli(Cwd(), "calibrate h.csv --array s.toml --mode integrated --estimator lls --out h.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "f3_nT must be a positive magnitude")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("h.json")));
}

}  // namespace
}  // namespace gradcomp
