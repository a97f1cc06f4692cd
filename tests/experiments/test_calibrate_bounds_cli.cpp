// calibrate's bounds: none by default, shown in the summary line, and the bounds the
// estimator actually applied recorded in the coefficients file.
#include <gtest/gtest.h>

#include "cli_support.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

TEST(CalibrateBounds, NoneByDefaultShownAndRecordedAsUsed) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const std::string lv = test::Quote(test::kSourceDir + "/experiments/lv2013.toml");
  ASSERT_EQ(RunCli(cwd, "simulate " + lv + " --samples 60 --out rec.csv").status, 0);
  const std::string base = "calibrate rec.csv --array " + lv + " --mode reference ";
  // lv2013's truth has b31 = -10.9 nT, outside the seed's box 0 <= b <= 10 nT: without
  // bounds (the default) ceres reaches the noise-free optimum F = 0, inside the box not.
  std::string out;
  ASSERT_EQ(RunCli(cwd, base + "--estimator ceres --out free.json", &out).status, 0);
  EXPECT_TRUE(Contains(out, ", bounds none")) << out;
  const CoefficientsFile free = ReadCoefficients(dir.File("free.json"));
  EXPECT_EQ(free.bounds, "none");
  EXPECT_LT(free.objective, 1e-12);
  ASSERT_EQ(RunCli(cwd, base + "--estimator ceres --bounds paper --out box.json", &out).status, 0);
  EXPECT_TRUE(Contains(out, ", bounds paper")) << out;
  const CoefficientsFile box = ReadCoefficients(dir.File("box.json"));
  EXPECT_EQ(box.bounds, "paper");
  EXPECT_GT(box.objective, 1.0);
  // lls ignores bounds: what it used is none, whatever was asked.
  ASSERT_EQ(RunCli(cwd, base + "--estimator lls --bounds paper --out lls.json", &out).status, 0);
  EXPECT_TRUE(Contains(out, ", bounds none")) << out;
  EXPECT_EQ(ReadCoefficients(dir.File("lls.json")).bounds, "none");
}

}  // namespace
}  // namespace gradcomp
