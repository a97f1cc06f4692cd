// `gradcomp estimators NAME` and `--markdown`: one estimator's settings with type,
// default and range, and the generated page; a value outside a listed range is refused
// by calibrate with the range the listing shows.
#include <gtest/gtest.h>

#include <cstdlib>

#include "cli_support.hpp"
#include "estimators/registry.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;

TEST(EstimatorsCli, PagmoIsLoadedByACmaesSolveAndByNothingElse) {
  // The dynamic loader says which libraries a process loads (LD_DEBUG=files, on the
  // child's stderr): libpagmo only where the cmaes estimator solves, through its module.
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const std::string lv = Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(RunCli(cwd, "simulate " + lv + " --samples 50 --out rec.csv").status, 0);
  ASSERT_EQ(::setenv("LD_DEBUG", "files", 1), 0);
  const auto lls = RunCli(cwd, "calibrate rec.csv --array " + lv + " --mode reference --estimator lls --out l.json");
  const auto cmaes = RunCli(cwd, "calibrate rec.csv --array " + lv +
                                     " --mode reference --estimator cmaes --max-evaluations 200 --out c.json");
  ::unsetenv("LD_DEBUG");
  EXPECT_EQ(lls.status, 0) << lls.err;
  EXPECT_EQ(cmaes.status, 0) << cmaes.err;
  EXPECT_TRUE(Contains(lls.err, "file=libfmt")) << "LD_DEBUG=files printed nothing: " << lls.err.substr(0, 500);
  EXPECT_FALSE(Contains(lls.err, "libpagmo"));
  EXPECT_TRUE(Contains(cmaes.err, "file=libpagmo")) << cmaes.err.substr(0, 500);
  EXPECT_TRUE(Contains(cmaes.err, "gradcomp_cmaes_pagmo"));
}

TEST(EstimatorsCli, DetailShowsEverySettingAndCalibrateEnforcesIt) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  std::string out;
  ASSERT_EQ(RunCli(cwd, "estimators cmaes", &out).status, 0);
  EXPECT_TRUE(Contains(out, "accuracy  global 0.001")) << out;
  EXPECT_TRUE(Contains(out, "back-end  pagmo2 ")) << out;
  EXPECT_TRUE(Contains(out, "integer, default 16, range [5, 100000]")) << out;
  EXPECT_TRUE(Contains(out, "number, default 0.3, range (0, 1]")) << out;
  ASSERT_EQ(RunCli(cwd, "estimators nlopt:LN_BOBYQA", &out).status, 0);
  EXPECT_TRUE(Contains(out, "initial_step")) << out;
  EXPECT_FALSE(Contains(out, "population")) << out;  // not a population algorithm

  const std::string lv = Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(RunCli(cwd, "simulate " + lv + " --samples 20 --out rec.csv").status, 0);
  const auto bad = RunCli(cwd, "calibrate rec.csv --array " + lv +
                                   " --mode reference --estimator cmaes --set population=4 --out c.json");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(Contains(bad.err, "setting 'population': expected an integer in [5, 100000], got '4'")) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("c.json")));
  const auto unknown = RunCli(cwd, "calibrate rec.csv --array " + lv +
                                       " --mode reference --estimator lls --set rank_tl=1e-6 --out c.json");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_TRUE(Contains(unknown.err, "(did you mean 'rank_tol'?)")) << unknown.err;
  EXPECT_TRUE(Contains(unknown.err, "gradcomp estimators lls")) << unknown.err;

  // The limits of an experiment file are calibrate's too; a limit is given once.
  const auto conflict = RunCli(cwd, "calibrate rec.csv --array " + lv +
                                        " --mode reference --estimator ga --max-iterations 30 --set generations=100 "
                                        "--out c.json");
  EXPECT_EQ(conflict.status, 2);
  EXPECT_TRUE(Contains(conflict.err, "max_iterations = 30 and generations = 100 both set")) << conflict.err;
  const auto tol = RunCli(cwd, "calibrate rec.csv --array " + lv +
                                   " --mode reference --estimator ceres --function-tolerance -1 --out c.json");
  EXPECT_EQ(tol.status, 2);
  EXPECT_TRUE(Contains(tol.err, "function_tolerance must be >= 0, got -1")) << tol.err;
  EXPECT_EQ(RunCli(cwd, "calibrate rec.csv --array " + lv +
                            " --mode reference --estimator ceres --function-tolerance 1e-10 --parameter-tolerance 1e-8 "
                            "--out c.json")
                .status,
            0);

  const auto typo = RunCli(cwd, "estimators cmaez");
  EXPECT_EQ(typo.status, 2);
  EXPECT_TRUE(Contains(typo.err, "did you mean 'cmaes'")) << typo.err;
  EXPECT_EQ(RunCli(cwd, "estimators ga --markdown").status, 2);
}

TEST(EstimatorsCli, MarkdownHasOneSectionAndOneRowPerEstimator) {
  test::TempDir dir;
  std::string out;
  ASSERT_EQ(RunCli(dir.path().string(), "estimators --markdown", &out).status, 0);
  for (const EstimatorInfo& e : DefaultRegistry().List()) {
    EXPECT_TRUE(Contains(out, "\n## " + e.name + "\n")) << e.name;
    EXPECT_TRUE(Contains(out, "| [`" + e.name + "`]")) << e.name;
    for (const SettingSpec& s : e.settings) EXPECT_TRUE(Contains(out, "| `" + s.name + "` |")) << e.name;
  }
}

}  // namespace
}  // namespace gradcomp
