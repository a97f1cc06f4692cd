// No command writes its output over one of its own inputs: the same file by the same
// path, by another path, through a symbolic link or a hard link -> exit 2, the input
// unchanged and nothing written.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

namespace fs = std::filesystem;
using test::Contains;
using test::RunCli;
using test::TempDir;

using test::kLv;

class Overwrite : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(RunCli(Cwd(), "simulate " + kLv + " --out rec.csv --samples 40").status, 0);
    ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --array " + kLv + " --mode reference --estimator lls --out c.json")
                  .status,
              0);
    fs::create_directory(dir.File("sub"));
    fs::create_symlink(dir.File("rec.csv"), dir.File("rec-link.csv"));
    fs::create_hard_link(dir.File("rec.csv"), dir.File("rec-hard.csv"));
    fs::create_symlink(dir.File("c.json"), dir.File("c-link.json"));
    test::WriteFile(dir.File("e.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
    fs::create_hard_link(dir.File("e.toml"), dir.File("e-hard.toml"));
  }
  std::string Cwd() const { return dir.path().string(); }

  // `args` must fail with exit 2 naming an input, and leave `input` as it was.
  void ExpectRefused(const std::string& args, const std::string& input) {
    const std::string before = test::ReadFile(dir.File(input));
    const auto r = RunCli(Cwd(), args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, "would replace an input")) << args << "\n" << r.err;
    EXPECT_EQ(test::ReadFile(dir.File(input)), before) << args;
  }
  TempDir dir;
};

TEST_F(Overwrite, CalibrateRefusesItsRecordingAndArrayByAnyPath) {
  const std::string cal = "calibrate rec.csv --array " + kLv + " --mode reference --estimator lls --out ";
  ExpectRefused(cal + "rec.csv", "rec.csv");
  ExpectRefused(cal + "./sub/../rec.csv", "rec.csv");
  ExpectRefused(cal + "rec-link.csv", "rec.csv");
  ExpectRefused(cal + "rec-hard.csv", "rec.csv");
  // The array file is an input too.
  const auto r = RunCli(Cwd(), "calibrate rec.csv --array e.toml --mode reference --estimator lls --out e-hard.toml");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(test::ReadFile(dir.File("e.toml")), test::ReadFile(dir.File("e-hard.toml")));
  EXPECT_TRUE(Contains(test::ReadFile(dir.File("e.toml")), "name = \"tiny\""));
  // Another output file is fine.
  EXPECT_EQ(RunCli(Cwd(), cal + "other.json").status, 0);
}

TEST_F(Overwrite, CompensateRefusesItsRecordingAndCoefficients) {
  ExpectRefused("compensate rec.csv --coeffs c.json --out rec.csv", "rec.csv");
  ExpectRefused("compensate rec.csv --coeffs c.json --out rec-hard.csv", "rec.csv");
  ExpectRefused("compensate rec.csv --coeffs c.json --out c.json", "c.json");
  ExpectRefused("compensate rec.csv --coeffs c-link.json --out ./c.json", "c.json");
  EXPECT_FALSE(fs::exists(dir.File("comp.csv")));
  EXPECT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs c.json --out comp.csv").status, 0);
}

TEST_F(Overwrite, SimulateRefusesItsScenario) {
  ExpectRefused("simulate e.toml --out e.toml", "e.toml");
  ExpectRefused("simulate e.toml --out e-hard.toml", "e.toml");
  ExpectRefused("simulate e-hard.toml --out sub/../e.toml", "e.toml");
}

TEST_F(Overwrite, RunRefusesAnOutputDirectoryHoldingItsExperiment) {
  // The experiment file is the --out "directory", or a file the run writes there.
  ExpectRefused("run e.toml --out e.toml --quiet", "e.toml");
  fs::create_directory(dir.File("out"));
  fs::create_hard_link(dir.File("e.toml"), dir.File("out/trials.csv"));
  ExpectRefused("run e.toml --out out --quiet", "e.toml");
  fs::create_directory(dir.File("out2"));
  fs::create_symlink(dir.File("e.toml"), dir.File("out2/table.md"));
  ExpectRefused("run out2/table.md --out out2 --quiet", "e.toml");
  EXPECT_FALSE(fs::exists(dir.File("out/results.sqlite")));
  EXPECT_FALSE(fs::exists(dir.File("out2/results.sqlite")));
}

TEST_F(Overwrite, MergeRefusesAnOutputThatIsAShardsFile) {
  for (int i = 1; i <= 2; ++i)
    ASSERT_EQ(RunCli(Cwd(), "run e.toml --shard " + std::to_string(i) + "/2 --out s" + std::to_string(i) + " --quiet")
                  .status,
              0);
  fs::create_directory(dir.File("m"));
  fs::create_hard_link(dir.File("s1/trials.csv"), dir.File("m/trials.csv"));
  ExpectRefused("merge s1 s2 --out m --quiet", "s1/trials.csv");
  fs::create_symlink(dir.File("s2"), dir.File("s2-link"));
  const auto r = RunCli(Cwd(), "merge s1 s2 --out s2-link --quiet");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir.File("m/results.sqlite")));
  EXPECT_EQ(RunCli(Cwd(), "merge s1 s2 --out merged --quiet").status, 0);
}

}  // namespace
}  // namespace gradcomp
