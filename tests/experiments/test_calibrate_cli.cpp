// calibrate, compensate and estimators as a user runs them, including bad input.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/config/config.hpp"
#include "model/io/recording_csv.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::TempDir;

using test::kLv;

class CalibrateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(RunCli(dir.path().string(), "simulate " + kLv + " --out rec.csv").status, 0);
  }
  std::string Cwd() const { return dir.path().string(); }
  TempDir dir;
};

TEST_F(CalibrateCli, CompensateWithTrueCoefficientsReturnsGref) {
  // True coefficients (seed eq. 14) written as a coefficients file by hand.
  const ExperimentConfig cfg = LoadExperiment(test::kSourceDir + "/experiments/lv2013.toml");
  CoefficientsFile c;
  c.positions_m = cfg.scenario.positions_m;
  c.coefficients = TrueCoefficients(cfg.scenario.vehicle);
  WriteCoefficients(dir.File("true.json"), c);
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs true.json --out comp.csv").status, 0);
  const Recording in = ReadRecordingCsv(dir.File("rec.csv"));
  const std::string out = test::ReadFile(dir.File("comp.csv"));
  // Read gxx..gzz back through the recording reader's tolerant header: they are extra
  // columns there, so parse them by name here.
  std::istringstream ss(out);
  std::string line, header;
  while (std::getline(ss, header) && header[0] == '#') {
  }
  std::vector<std::string> names;
  {
    std::stringstream hs(header);
    std::string f;
    while (std::getline(hs, f, ',')) names.push_back(f);
  }
  const auto col = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  ASSERT_LT(col("gxx"), names.size());
  ASSERT_LT(col("gm_zz"), names.size());
  ASSERT_LT(col("b1x"), names.size());  // input columns kept
  std::size_t row = 0;
  double worst = 0;
  while (std::getline(ss, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    ASSERT_EQ(f.size(), names.size());
    const Mat3 gref = in.Gref(row);
    for (int i = 0; i < 9; ++i)
      worst = std::max(worst, std::abs(std::stod(f[col(std::string("g") + kTensorSuffix[i])]) - gref(i / 3, i % 3)));
    ++row;
  }
  EXPECT_EQ(row, in.rows);
  EXPECT_LT(worst, 1e-6);

  // Keys beyond the SPEC's ("keys at least") are accepted and ignored: the same
  // coefficients with extra keys compensate to the same file.
  nlohmann::json j = nlohmann::json::parse(test::ReadFile(dir.File("true.json")));
  j["note"] = "edited by hand";
  j["extra_matrix"] = {{1, 2}, {3, 4}};
  j["uncertainty"] = {{"anything", nullptr}};
  test::WriteFile(dir.File("extra.json"), j.dump());
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs extra.json --out comp2.csv").status, 0);
  EXPECT_EQ(test::ReadFile(dir.File("comp2.csv")), out);
}

TEST_F(CalibrateCli, EveryListedEstimatorCalibratesAndCompensates) {
  std::string listing;
  ASSERT_EQ(RunCli(Cwd(), "estimators", &listing).status, 0);
  EXPECT_TRUE(Contains(listing, "lls"));
  EXPECT_TRUE(Contains(listing, "ignored"));  // lls says it ignores bounds
  for (const std::string name : {"lls", "ceres", "ipopt", "nlopt:LD_LBFGS"}) {
    std::string out;
    const auto r = RunCli(Cwd(),
                          "calibrate rec.csv --array " + kLv + " --mode reference --estimator " + Quote(name) +
                              " --bounds none --samples 50 --out c.json",
                          &out);
    ASSERT_EQ(r.status, 0) << name;
    EXPECT_TRUE(Contains(out, "rank 36 of 36")) << out;
    const CoefficientsFile c = ReadCoefficients(dir.File("c.json"));
    EXPECT_EQ(c.rank, 36);
    EXPECT_EQ(c.samples, 50);
    EXPECT_EQ(c.estimator, name);
    ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs c.json --out comp.csv").status, 0) << name;
  }
}

TEST_F(CalibrateCli, BadInputExitsTwoWithoutOutput) {
  struct Case {
    std::string args, expect;
  };
  const std::vector<Case> cases = {
      {"calibrate rec.csv --array " + kLv + " --mode reference --estimator simplex --out c.json", "valid names"},
      {"calibrate rec.csv --array " + kLv + " --mode both --estimator lls --out c.json", "constraint, reference, scalar or integrated"},
      {"calibrate rec.csv --array " + kLv + " --mode constraint --estimator lls --samples 3 --out c.json",
       "at least 4"},
      {"calibrate rec.csv --array " + kLv + " --mode constraint --estimator lls --bounds loose --out c.json",
       "paper or none"},
      {"calibrate rec.csv --array " + kLv + " --mode constraint --estimator ga --set population=1 --out c.json",
       "population"},
      {"calibrate missing.csv --array " + kLv + " --mode constraint --estimator lls --out c.json", "missing.csv"},
      {"calibrate rec.csv --array rec.csv --mode constraint --estimator lls --out c.json", "rec.csv"},
      {"compensate rec.csv --coeffs rec.csv --out c.csv", "JSON"},
      {"compensate rec.csv --coeffs wrong_format.json --out c.csv", "format"},
      {"compensate rec.csv --coeffs wrong_shape.json --out c.csv", "\"k\""},
      // Found by fuzzing: a number too large for a double used to end in exit 1.
      {"compensate rec.csv --coeffs overflow.json --out c.csv", "overflow.json"},
      {"compensate rec.csv --coeffs twice.json --out c.csv", "twice.json: key \"k\" appears twice"},
      {"compensate rec.csv --coeffs nested_twice.json --out c.csv", "key \"sigma_nT\" appears twice"},
      {"compensate rec.csv --coeffs huge.json --out c.csv", "huge.json: key \"b[1][2]\": expected a number within +-1e+15, got 1e+300"},
      {"compensate rec.csv --coeffs empty.json --out c.csv", "empty.json: not valid JSON"},
      {"compensate rec.csv --coeffs string_k.json --out c.csv", "key \"k\""},
  };
  const std::string good_tail = R"("positions_m": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],
      "k": [[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0,0,0]], "b": [[0,0,0],[0,0,0],[0,0,0]])";
  test::WriteFile(dir.File("twice.json"), R"({"format": "gradcomp-coefficients/1", "k": [], )" + good_tail + "}");
  test::WriteFile(dir.File("nested_twice.json"), R"({"format": "gradcomp-coefficients/1", )" + good_tail +
                                                     R"(, "uncertainty": {"sigma_nT": 1, "sigma_nT": 2}})");
  test::WriteFile(dir.File("huge.json"), R"({"format": "gradcomp-coefficients/1",
      "positions_m": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],
      "k": [[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0,0,0],[0,0,0,0,0,0,0,0,0]], "b": [[0,0,0],[0,0,1e300],[0,0,0]]})");
  test::WriteFile(dir.File("empty.json"), "");
  test::WriteFile(dir.File("string_k.json"), R"({"format": "gradcomp-coefficients/1",
      "positions_m": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "k": "zero", "b": [[0,0,0],[0,0,0],[0,0,0]]})");
  test::WriteFile(dir.File("wrong_format.json"), R"({"format": "something-else/2"})");
  test::WriteFile(dir.File("overflow.json"), R"({"format": "gradcomp-coefficients/1", "objective": -0.42e76621892812313})");
  test::WriteFile(dir.File("wrong_shape.json"),
                  R"({"format": "gradcomp-coefficients/1", "positions_m": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],
                      "k": [[0,0,0]], "b": [[0,0,0],[0,0,0],[0,0,0]]})");
  for (const auto& c : cases) {
    const auto r = RunCli(Cwd(), c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.expect)) << c.args << "\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.File("c.json"))) << c.args;
    EXPECT_FALSE(std::filesystem::exists(dir.File("c.csv"))) << c.args;
  }
  for (const auto& e : dir.Entries()) EXPECT_EQ(e.find(".tmp."), std::string::npos) << e;
}

TEST_F(CalibrateCli, CoefficientUncertaintyFromGivenOrEstimatedSigma) {
  // experiments/noise.toml simulates sigma = 1 nT: the estimate from the residuals
  // must find it, and the standard errors scale with sigma.
  const std::string noise = Quote(test::kSourceDir + "/experiments/noise.toml");
  ASSERT_EQ(RunCli(Cwd(), "simulate " + noise + " --out n.csv --samples 400").status, 0);
  ASSERT_EQ(RunCli(Cwd(), "calibrate n.csv --array " + noise + " --mode reference --estimator lls --out e.json").status, 0);
  ASSERT_EQ(RunCli(Cwd(), "calibrate n.csv --array " + noise +
                              " --mode reference --estimator lls --sigma 2 --out g.json").status, 0);
  const auto e = nlohmann::json::parse(test::ReadFile(dir.File("e.json")))["uncertainty"];
  const auto g = nlohmann::json::parse(test::ReadFile(dir.File("g.json")))["uncertainty"];
  EXPECT_NEAR(e["sigma_nT"].get<double>(), 1.0, 0.05);
  EXPECT_EQ(g["sigma_nT"].get<double>(), 2.0);
  ASSERT_EQ(e["theta_standard_error"].size(), 36u);
  ASSERT_EQ(e["theta_covariance"].size(), 36u);
  for (int i = 0; i < 36; ++i) {
    const double se = e["theta_standard_error"][i].get<double>(), sg = g["theta_standard_error"][i].get<double>();
    EXPECT_GT(se, 0.0);
    EXPECT_NEAR(sg / se, 2.0 / e["sigma_nT"].get<double>(), 1e-9);
  }
}

TEST_F(CalibrateCli, ReferenceModeWithoutGrefWarnsAndAssumesZero) {
  // Keep only the sensor columns: a recording from a magnetically quiet area.
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  std::string text = "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n";
  for (std::size_t s = 0; s < rec.rows; ++s) {
    for (int i = 0; i < 12; ++i) text += fmt::format("{}{}", i ? "," : "", rec.Row(s)[i]);
    text += "\n";
  }
  test::WriteFile(dir.File("quiet.csv"), text);
  const auto r = RunCli(Cwd(), "calibrate quiet.csv --array " + kLv + " --mode reference --estimator lls --out q.json");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "warning")) << r.err;
  EXPECT_TRUE(Contains(r.err, "zero reference")) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir.File("q.json")));
}

}  // namespace
}  // namespace gradcomp
