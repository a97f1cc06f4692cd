// Seeds: every unsigned 64-bit seed is accepted (command line and experiment file),
// anything else refused; one trial of a run directory reruns bit for bit apart from
// its times.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <filesystem>
#include <sstream>

#include "cli_support.hpp"
#include "experiments/config/config.hpp"
#include "model/io/recording_csv.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;

using test::kLv;

TEST(Seed, ParseSeedAcceptsTheWholeUnsigned64BitRangeOnly) {
  EXPECT_EQ(ParseSeed("0", "--seed"), 0u);
  EXPECT_EQ(ParseSeed("9223372036854775808", "--seed"), std::uint64_t{1} << 63);
  EXPECT_EQ(ParseSeed("18446744073709551615", "--seed"), ~std::uint64_t{0});
  for (const char* bad : {"18446744073709551616", "99999999999999999999999", "-1", "+1", "1.5", "1e3", "", "abc",
                          " 1", "0x10"})
    EXPECT_THROW(ParseSeed(bad, "--seed"), InputError) << bad;
}

TEST(Seed, SimulateTakesSeedsAbove2To63AndRefusesTheRest) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "simulate " + kLv + " --samples 5 --seed 18446744073709551615 --out a.csv").status, 0);
  ASSERT_EQ(RunCli(cwd, "simulate " + kLv + " --samples 5 --seed 9223372036854775807 --out b.csv").status, 0);
  // Not clamped: 2^64 - 1 and 2^63 - 1 are different seeds, hence different data.
  EXPECT_NE(test::ReadFile(dir.File("a.csv")), test::ReadFile(dir.File("b.csv")));
  EXPECT_TRUE(Contains(test::ReadFile(dir.File("a.csv")), "seed 18446744073709551615"));
  // The same seed in the experiment file (a string: TOML integers stop at 2^63 - 1).
  std::string toml = test::ReadFile(test::kSourceDir + "/experiments/lv2013.toml");
  toml.replace(toml.find("seed = 2013"), 11, "seed = \"18446744073709551615\"");
  test::WriteFile(dir.File("big.toml"), toml);
  ASSERT_EQ(RunCli(cwd, "simulate big.toml --samples 5 --out c.csv").status, 0);
  EXPECT_EQ(ReadRecordingCsv(dir.File("c.csv")).b_nT, ReadRecordingCsv(dir.File("a.csv")).b_nT);

  for (const char* bad : {"18446744073709551616", "-1", "1.5", "seven"}) {
    const auto r = RunCli(cwd, "simulate " + kLv + " --samples 5 --seed " + Quote(bad) + " --out d.csv");
    EXPECT_EQ(r.status, 2) << bad << r.err;
    EXPECT_TRUE(Contains(r.err, "gradcomp: error: --seed")) << bad << r.err;
    EXPECT_TRUE(Contains(r.err, "18446744073709551615")) << bad << r.err;
    if (std::string(bad) != "-1") continue;  // one is enough: the same parser
    const auto c = RunCli(cwd, "calibrate a.csv --array " + kLv +
                                   " --mode reference --estimator ga --seed " + Quote(bad) + " --out e.json");
    EXPECT_EQ(c.status, 2) << bad << c.err;
    EXPECT_TRUE(Contains(c.err, "gradcomp: error: --seed")) << bad << c.err;
  }
  for (const char* bad : {"seed = -1", "seed = \"12x\"", "seed = \"18446744073709551616\""}) {
    std::string t = test::ReadFile(test::kSourceDir + "/experiments/lv2013.toml");
    t.replace(t.find("seed = 2013"), 11, bad);
    test::WriteFile(dir.File("bad.toml"), t);
    const auto r = RunCli(cwd, "simulate bad.toml --samples 5 --out f.csv");
    EXPECT_EQ(r.status, 2) << bad << r.err;
    EXPECT_TRUE(Contains(r.err, "bad.toml")) << r.err;
    EXPECT_TRUE(Contains(r.err, "seed")) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("d.csv")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("f.csv")));
}

TEST(Seed, RerunOfOneTrialReproducesItsRowsApartFromTimes) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("tiny.toml"), std::string(test::kTinyExperiment) +
                                             "\n[estimators]\nnames = [\"lls\", \"ga\"]\n[estimators.ga]\n"
                                             "generations = 5\npopulation = 20\n");
  ASSERT_EQ(RunCli(cwd, "run tiny.toml --out r --quiet --threads 2").status, 0);
  const std::string trials = test::ReadFile(dir.File("r/trials.csv"));
  // The estimator's seed is recorded and derived as documented.
  const std::uint64_t trial_seed = DeriveSeed({7, 0, 2});
  EXPECT_TRUE(Contains(trials, fmt::format(",{},", trial_seed))) << trials;
  std::string out;
  const auto r = test::RunCliBoth(cwd, "rerun r --trial 0/2", &out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "trial 0/2 (4 rows) is identical")) << r.err;
  EXPECT_TRUE(Contains(out, "point,repetition,seed,estimator_seed,estimator")) << out;
  EXPECT_TRUE(Contains(out, fmt::format("0,2,{},", trial_seed))) << out;
  // A changed row is reported as a difference (exit 1).
  std::string edited = trials;
  const std::string needle = fmt::format("0,2,{},", trial_seed);
  const auto at = edited.find(needle);
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, needle.size(), fmt::format("0,2,{},", trial_seed + 1));
  test::WriteFile(dir.File("r/trials.csv"), edited);
  const auto d = RunCli(cwd, "rerun r --trial 0/2");
  EXPECT_EQ(d.status, 1) << d.err;
  EXPECT_TRUE(Contains(d.err, "differs")) << d.err;
  // Bad trial ids are bad input.
  for (const char* bad : {"0/3", "1/0", "x", "0-1", "-1/0"}) {
    const auto b = RunCli(cwd, std::string("rerun r --trial ") + bad);
    EXPECT_EQ(b.status, 2) << bad << b.err;
    EXPECT_TRUE(Contains(b.err, "--trial")) << bad << b.err;
  }
}

}  // namespace
}  // namespace gradcomp
