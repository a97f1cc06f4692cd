// The commands that write a directory (run, merge) never write over one of their own
// inputs: the experiment file or a shard's file, in the output directory by any path,
// symbolic link or hard link -> exit 2, the input unchanged and nothing written. (The
// commands that write one file: the table of writers in test_output_targets_cli.cpp.)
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


class Overwrite : public ::testing::Test {
 protected:
  void SetUp() override {
    test::WriteFile(dir.File("e.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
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

TEST_F(Overwrite, RunRefusesAnOutputDirectoryHoldingItsExperiment) {
  // The experiment file is the --out "directory", or a file the run writes there.
  ExpectRefused("run e.toml --out e.toml --quiet", "e.toml");
  fs::create_directory(dir.File("out"));
  fs::create_hard_link(dir.File("e.toml"), dir.File("out/trials.csv"));
  ExpectRefused("run e.toml --out out --quiet", "e.toml");
  fs::create_directory(dir.File("out2"));
  fs::create_symlink(dir.File("e.toml"), dir.File("out2/table.md"));
  ExpectRefused("run out2/table.md --out out2 --quiet", "e.toml");
  // The report a run writes at its end is refused at its start.
  fs::create_directory(dir.File("out3"));
  fs::create_hard_link(dir.File("e.toml"), dir.File("out3/report.html"));
  ExpectRefused("run out3/report.html --out out3 --report --quiet", "e.toml");
  EXPECT_FALSE(fs::exists(dir.File("out/results.sqlite")));
  EXPECT_FALSE(fs::exists(dir.File("out2/results.sqlite")));
  EXPECT_FALSE(fs::exists(dir.File("out3/results.sqlite")));
}

// `table --write` rewrites the tables its run directory derives from its database
// (they are its outputs, not its inputs): each comes back, the same as the run wrote it.
TEST_F(Overwrite, TableWriteRewritesTheTablesOfItsOwnRunDirectory) {
  ASSERT_EQ(RunCli(Cwd(), "run e.toml --out run --quiet").status, 0);
  for (const char* f : {"trials.csv", "summary.csv", "table.md", "table.tex"}) {
    const std::string before = test::ReadFile(dir.File(std::string("run/") + f));
    fs::remove(dir.File(std::string("run/") + f));
    const auto r = RunCli(Cwd(), "table run --write");
    ASSERT_EQ(r.status, 0) << f << "\n" << r.err;
    EXPECT_EQ(test::ReadFile(dir.File(std::string("run/") + f)), before) << f;
  }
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
