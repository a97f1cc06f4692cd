// `gradcomp arrays`: what each array preset sees, one array from a file, and degenerate
// or malformed arrays refused with exit 2.
#include <gtest/gtest.h>

#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::RunCliBoth;

TEST(ArraysCli, EveryPresetWithItsRanksAndComponents) {
  test::TempDir dir;
  std::string out;
  ASSERT_EQ(RunCli(dir.path().string(), "arrays", &out).status, 0);
  // The seed's array: the constraint mode sees 16 of 36 (docs/identifiability.md).
  EXPECT_TRUE(Contains(out, "trirectangular: 4 sensors, baselines span a volume")) << out;
  EXPECT_TRUE(Contains(out, "constraint  rank 16 of 36 (4 equations per sample: 0 redundancy, 4 symmetry and trace)"))
      << out;
  EXPECT_TRUE(Contains(out, "constraint  rank 64 of 84")) << out;
  EXPECT_TRUE(Contains(out, "reference   rank 84 of 84 (21 equations per sample)")) << out;
  EXPECT_TRUE(Contains(out, "constraint  rank 28 of 48")) << out;
  EXPECT_TRUE(Contains(out, "infers Gxz Gyz Gzz from symmetry and zero trace")) << out;
  EXPECT_TRUE(Contains(out, "cannot see Gyy Gyz Gzy Gzz (unobservable: Gyy - Gzz, Gyz + Gzy)")) << out;
  // Tensor noise per component for 1 nT: trirectangular 1 m, sqrt(18 / 9) and sqrt(7.2 / 9).
  EXPECT_TRUE(Contains(out, "difference algorithm 1.41 nT/m")) << out;
  EXPECT_TRUE(Contains(out, "fitted symmetric traceless tensor 0.894 nT/m")) << out;
}

TEST(ArraysCli, OneArrayFromAFileOrAPreset) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("five.toml"),
                  "[array]\npositions_m = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]\n");
  std::string out;
  ASSERT_EQ(RunCli(cwd, "arrays --array five.toml", &out).status, 0);
  EXPECT_TRUE(Contains(out, "positions: 5 sensors, baselines span a volume")) << out;
  // 3 (N - 1 - 3) = 3 redundancy + 4 symmetry and trace = 7 per sample: 28 of 48.
  EXPECT_TRUE(Contains(out, "constraint  rank 28 of 48 (7 equations per sample: 3 redundancy, 4 symmetry and trace)"))
      << out;
  ASSERT_EQ(RunCli(cwd, "arrays --layout line --sensors 4 --axis z --baseline-m 0.5", &out).status, 0);
  EXPECT_TRUE(Contains(out, "line: 4 sensors, baselines span a line")) << out;
  EXPECT_TRUE(Contains(out, "measures Gxz Gyz Gzz; infers Gzx Gzy")) << out;
  EXPECT_TRUE(Contains(out, "constraint  rank 24 of 36")) << out;
}

TEST(ArraysCli, DegenerateAndMalformedArraysExit2) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("flat.toml"),
                  "[array]\npositions_m = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]\ndimension = 3\n");
  std::string out;
  auto r = RunCliBoth(cwd, "arrays --array flat.toml", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "flat.toml: degenerate array geometry")) << r.err;
  EXPECT_TRUE(Contains(r.err, "condition number")) << r.err;
  EXPECT_TRUE(Contains(r.err, "as a plane it measures")) << r.err;
  EXPECT_TRUE(out.empty()) << out;
  test::WriteFile(dir.File("typo.toml"), "[array]\nlayout = \"cube\"\nbaseline = 1\n");
  r = RunCliBoth(cwd, "arrays --array typo.toml", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "baseline")) << r.err;
  EXPECT_EQ(RunCli(cwd, "arrays --layout hexagon").status, 2);
  EXPECT_EQ(RunCli(cwd, "arrays --layout cube --sensors 5").status, 2);
  EXPECT_EQ(RunCli(cwd, "arrays --layout cube --baseline-m 0").status, 2);
  EXPECT_EQ(RunCli(cwd, "arrays --sensors 5").status, 2);
}

}  // namespace
}  // namespace gradcomp
