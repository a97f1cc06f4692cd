// Bad input is exit 2 with a message naming the file, never exit 1 with an internal
// text: a directory where a file is expected (every reader of a whole file), an output
// directory that cannot be written (refused before the work), a run directory whose
// database was damaged or edited.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "sqlite_support.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

namespace fs = std::filesystem;
using test::Contains;
using test::RunCli;

struct Case {
  const char* name;
  const char* args;  // D is the directory given where a file is expected
};
const Case kDirectoryCases[] = {
    {"import_map", "import rec.csv --map D --out x.csv"},
    {"calibrate_map", "calibrate rec.csv --map D --array lv.toml --estimator lls --mode reference --out c.json"},
    {"calibrate_prior", "calibrate rec.csv --array lv.toml --estimator lls --mode reference --prior D --out c.json"},
    {"calibrate_array", "calibrate rec.csv --array D --estimator lls --mode reference --out c.json"},
    {"compensate_coeffs", "compensate rec.csv --coeffs D --out y.csv"},
    {"locate_background", "locate rec.csv --array lv.toml --background D --out l.csv"},
    {"field_cof", "field --cof D --lat 0 --lon 0 --height-km 0 --date 2026"},
    {"simulate_scenario", "simulate D --out z.csv"},
    {"run_experiment", "run D --out r --quiet"},
    {"arrays_study", "arrays --experiment D --out ar"},
};

class DirectoryAsFile : public ::testing::TestWithParam<Case> {};

TEST_P(DirectoryAsFile, IsExitTwoNamingTheDirectory) {
  test::TempDir dir;
  test::WriteFile(dir.File("lv.toml"), test::ReadFile(test::kLv2013));
  ASSERT_EQ(RunCli(dir.path().string(), "simulate lv.toml --samples 30 --out rec.csv").status, 0);
  fs::create_directory(dir.File("D"));
  const auto r = RunCli(dir.path().string(), GetParam().args);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "D: a directory, not a file: expected")) << r.err;
  EXPECT_FALSE(Contains(r.err, "internal error")) << r.err;
}

INSTANTIATE_TEST_SUITE_P(EveryReader, DirectoryAsFile, ::testing::ValuesIn(kDirectoryCases),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

// An output directory that cannot be made (a file is in the way) is refused before the
// run or the study: nothing computed, nothing written.
TEST(OutputDirectory, ThatCannotBeWrittenIsRefusedBeforeTheWork) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("file"), "not a directory\n");
  test::WriteFile(dir.File("tiny.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
  test::WriteFile(dir.File("study.toml"), test::kTinyStudy);
  for (const std::string args : {"run tiny.toml --out file/r --quiet", "arrays --experiment study.toml --out file/r"}) {
    const auto r = RunCli(cwd, args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, "file/r: cannot create the output directory")) << r.err;
    // Refused before the study's cases ran (the study prints one line per case).
    EXPECT_FALSE(Contains(r.err, "trirectangular")) << r.err;
  }
  EXPECT_EQ(test::ReadFile(dir.File("file")), "not a directory\n");
}

// A run directory's database with a value that is not JSON (edited by hand, damaged):
// the commands that read it say which value, exit 2.
TEST(DamagedRunDatabase, AValueThatIsNotJsonIsExitTwoNamingIt) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("tiny.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
  ASSERT_EQ(RunCli(cwd, "run tiny.toml --out r --quiet").status, 0);
  fs::copy(dir.File("r"), dir.File("keys"), fs::copy_options::recursive);
  test::ExecSql(dir.File("keys/results.sqlite"), "UPDATE points SET keys = '{not json' WHERE point = 0");
  fs::copy(dir.File("r"), dir.File("backends"), fs::copy_options::recursive);
  test::ExecSql(dir.File("backends/results.sqlite"), "UPDATE meta SET value = '[1, 2' WHERE key = 'backends'");
  const struct {
    const char* args;
    const char* says;
  } cases[] = {
      {"table keys", "point 0's keys is not valid JSON"},
      {"report keys --out k.html", "point 0's keys is not valid JSON"},
      {"run tiny.toml --out keys --resume --quiet", "point 0's keys is not valid JSON"},
      {"run tiny.toml --out backends --resume --quiet", "meta 'backends' is not valid JSON"},
  };
  for (const auto& c : cases) {
    const auto r = RunCli(cwd, c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.says)) << c.args << "\n" << r.err;
  }
}

}  // namespace
}  // namespace gradcomp
