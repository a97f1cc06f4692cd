// run --dry-run names the output directory and says when a run would collide with it.
#include <gtest/gtest.h>

#include <filesystem>

#include "cli_support.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

TEST(DryRun, ShowsTheOutputDirectoryAndACollision) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("tiny.toml"), std::string(test::kTinyExperiment) + "\n[estimators]\nnames = [\"lls\"]\n");
  std::string out;
  ASSERT_EQ(RunCli(cwd, "run tiny.toml --dry-run", &out).status, 0);
  EXPECT_TRUE(Contains(out, "1 sweep point(s) x 3 repetition(s) = 3 trials")) << out;
  EXPECT_TRUE(Contains(out, "output directory results/tiny (new)")) << out;
  std::filesystem::create_directories(dir.File("old"));
  test::WriteFile(dir.File("old/results.sqlite"), "");
  ASSERT_EQ(RunCli(cwd, "run tiny.toml --dry-run --out old", &out).status, 0);
  EXPECT_TRUE(Contains(out, "output directory old: collision: it already holds a run")) << out;
  ASSERT_EQ(RunCli(cwd, "run tiny.toml --dry-run --out old --resume", &out).status, 0);
  EXPECT_TRUE(Contains(out, "--resume continues it")) << out;
  EXPECT_FALSE(std::filesystem::exists(dir.File("results")));  // a dry run creates nothing
}

}  // namespace
}  // namespace gradcomp
